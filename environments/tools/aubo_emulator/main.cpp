// aubo_emulator: an AUBO controller on loopback for the bridge's tests (emulator.hpp). This file: the command
// line, the listening sockets and the poll loop that moves request lines in and answers out.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "arcs.hpp"
#include "emulator.hpp"

namespace {

using aacher::emulator::Client;
using aacher::emulator::Clock;
using aacher::emulator::Emulator;
using aacher::emulator::json;

volatile std::sig_atomic_t g_stop = 0;

struct Options {
  int port = 0, state_port = -1, state_interval_ms = 10, servo_timeout_periods = 0;
  double period = 0.1;
  std::string urdf = aacher::aubo::default_urdf(), log_path, robot_name = "rob1";
  bool collisions = true;
  std::vector<std::pair<std::string, int>> faults;
};

void usage() {
  std::fprintf(stderr,
               "usage: aubo_emulator [--port N] [--period S] [--urdf PATH] [--log FILE] [--collisions on|off]\n"
               "                     [--state-port N] [--state-interval-ms N] [--robot-name NAME]\n"
               "                     [--servo-timeout-periods N] [--fault NAME[=VALUE]]...\n"
               "Serves 127.0.0.1:N (0: a free port); prints 'listening on 127.0.0.1:PORT' first.\n"
               "--state-port: also stream the state (one JSON line per sample, every N ms, default 10) on that\n"
               "port (0: a free one), printed second as 'state stream on 127.0.0.1:PORT'.\n"
               "One servoJoint advances the simulated arm by S seconds (default 0.1, the bridge's control_period).\n"
               "--servo-timeout-periods N: servo mode without a servoJoint for N periods stops the arm and leaves\n"
               "servo mode (0, the default: never).\n"
               "Faults: drop_connection delay_ms=N jitter_ms=N stop_answering protective_stop estop fault_mode\n"
               "        servo_error=CODE freeze_arm garbage huge_line wrong_id wrong_type stall_stream=MS (0: until\n"
               "        clear) chatter=0|1 stop_error=CODE clear; over JSON-RPC also result (method, result, count)\n");
}

// Fills o from the command line; returns -1 to go on, else the exit status.
int parse_options(int argc, char **argv, Options &o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a != "--port" && a != "--period" && a != "--state-port" && a != "--state-interval-ms" && a != "--urdf" &&
        a != "--log" && a != "--collisions" && a != "--robot-name" && a != "--servo-timeout-periods" &&
        a != "--fault") {
      usage();
      return 2;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "aubo_emulator: %s needs a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    try {
      if (a == "--port") o.port = std::stoi(v);
      if (a == "--period") o.period = std::stod(v);
      if (a == "--state-port") o.state_port = std::stoi(v);
      if (a == "--state-interval-ms") o.state_interval_ms = std::stoi(v);
      if (a == "--servo-timeout-periods") o.servo_timeout_periods = std::stoi(v);
      if (a == "--urdf") o.urdf = v;
      if (a == "--log") o.log_path = v;
      if (a == "--robot-name" && v.empty()) throw std::invalid_argument(v);
      if (a == "--robot-name") o.robot_name = v;
      if (a == "--collisions" && v != "on" && v != "off") throw std::invalid_argument(v);
      if (a == "--collisions") o.collisions = v == "on";
      const size_t eq = v.find('=');
      if (a == "--fault") o.faults.push_back({v.substr(0, eq), eq == std::string::npos ? 1 : std::stoi(v.substr(eq + 1))});
    } catch (const std::exception &) {
      std::fprintf(stderr, "aubo_emulator: bad value for %s\n", a.c_str());
      return 2;
    }
  }
  const bool bad = o.port < 0 || o.port > 65535 || o.state_port < -1 || o.state_port > 65535 ||
                   !(o.period >= 0.001 && o.period <= 1) || o.state_interval_ms < 1 || o.state_interval_ms > 10000 ||
                   o.servo_timeout_periods < 0 || o.servo_timeout_periods > 100000;
  if (bad)
    std::fprintf(stderr, "aubo_emulator: --port, --state-port, --period, --state-interval-ms or "
                         "--servo-timeout-periods out of range\n");
  return bad ? 2 : -1;
}

// The emulator for o; returns -1 to go on, else the exit status.
int build(const Options &o, Emulator &emu) {
  try {
    aacher::aubo::SimOptions so;
    so.urdf = o.urdf;
    so.period = o.period;
    emu.sim_period = o.period;
    emu.sim = std::make_unique<aacher::aubo::AuboSim>(so);
    emu.sim->set_state({0, 0, 0, 0});
  } catch (const std::exception &e) {
    std::fprintf(stderr, "aubo_emulator: cannot build the arm from '%s': %s\n", o.urdf.c_str(), e.what());
    return 1;
  }
  emu.collisions = o.collisions;
  emu.servo_timeout_periods = o.servo_timeout_periods;
  emu.robot_name = o.robot_name;
  emu.stream_interval = std::chrono::milliseconds(o.state_interval_ms);
  if (!o.log_path.empty() && !(emu.log = std::fopen(o.log_path.c_str(), "w"))) {
    std::fprintf(stderr, "aubo_emulator: cannot write --log '%s': %s\n", o.log_path.c_str(), std::strerror(errno));
    return 1;
  }
  for (const auto &[name, v] : o.faults) {
    try {
      emu.inject({{"fault", name}, {"value", v}, {"count", -1}}, -1);
    } catch (const std::exception &e) {
      std::fprintf(stderr, "aubo_emulator: --fault: %s\n", e.what());
      return 2;
    }
  }
  return -1;
}

// A listening socket on 127.0.0.1:p (0: a free port); returns the fd (-1 on failure) and sets p to the port.
int listen_on(int &p) {
  const int one = 1;
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // loopback only
  addr.sin_port = htons(static_cast<uint16_t>(p));
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) != 0 || ::listen(fd, 64) != 0) {
    std::fprintf(stderr, "aubo_emulator: cannot listen on 127.0.0.1:%d: %s\n", p, std::strerror(errno));
    if (fd >= 0) ::close(fd);
    return -1;
  }
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr *>(&addr), &len);
  p = ntohs(addr.sin_port);
  return fd;
}

int accept_one(int lfd) {
  const int one = 1;
  const int cfd = ::accept4(lfd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (cfd >= 0) setsockopt(cfd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  return cfd;
}

int ms_until(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t - Clock::now()).count();
  return static_cast<int>(std::max<long long>(ms, 0)) + 1;
}

// Moves the answers that are due into the output buffers; returns how long poll may wait for the next one.
int release_due(Emulator &emu) {
  int timeout = 200;
  const auto now = Clock::now();
  for (auto &c : emu.clients) {
    while (!c->scheduled.empty() && c->scheduled.front().at <= now) {
      c->out += c->scheduled.front().bytes;
      c->scheduled.pop_front();
    }
    if (!c->scheduled.empty()) timeout = std::min(timeout, ms_until(c->scheduled.front().at));
  }
  return timeout;
}

// Sends what c's output holds, as far as the socket takes it; false when the socket failed.
bool flush(Client &c) {
  if (c.out.empty()) return true;
  const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  if (n > 0) c.out.erase(0, static_cast<size_t>(n));
  return n >= 0 || errno == EAGAIN;
}

// Sends and receives for one client after poll; false when it is gone (or hostile: a line over the cap).
bool serve(Emulator &emu, Client &c, short revents) {
  if (revents & (POLLERR | POLLNVAL)) return false;
  if ((revents & POLLOUT) && !flush(c)) return false;
  if (!(revents & (POLLIN | POLLHUP))) return true;
  char buf[65536];
  const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
  if (n <= 0 && !(n < 0 && errno == EAGAIN)) return false;
  if (n > 0) c.in.append(buf, static_cast<size_t>(n));
  for (size_t nl; (nl = c.in.find('\n')) != std::string::npos;) {
    const std::string line = c.in.substr(0, nl);
    c.in.erase(0, nl + 1);
    emu.handle(c, line);
  }
  return c.in.size() <= aacher::aubo::arcs::kMaxLine;
}

void drop(Emulator &emu, size_t i) {
  ::close(emu.clients[i]->fd);
  emu.clients.erase(emu.clients.begin() + static_cast<long>(i));
}

// One pass: due answers out, the state stream's sample, the timers, new clients in, requests read, answers sent,
// dropped clients closed. The period of an accepted servoJoint is simulated when a robot call needs it or, at the
// latest, once the clients have been quiet for a millisecond (so a request right after it is not held up).
void run_once(Emulator &emu, int lfd, int sfd) {
  int timeout = emu.check_timers(release_due(emu));
  if (emu.advance_pending) timeout = std::min(timeout, 1);
  for (auto &c : emu.clients) emu.chatter(*c);
  if (sfd >= 0) {  // the state stream: wake up for the next sample, take a new reader
    emu.stream_tick();
    timeout = std::min(timeout, ms_until(emu.next_sample));
    pollfd sp{sfd, POLLIN, 0};
    if (::poll(&sp, 1, 0) > 0 && (sp.revents & POLLIN))
      if (const int cfd = accept_one(sfd); cfd >= 0) emu.stream_clients.push_back(cfd);
  }
  std::vector<pollfd> fds{{lfd, POLLIN, 0}};
  for (auto &c : emu.clients) fds.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
  if (sfd >= 0) fds.push_back({sfd, POLLIN, 0});  // last: wakes the loop for a new stream reader
  const int ready = ::poll(fds.data(), fds.size(), timeout);
  if (ready < 0) return;  // EINTR: g_stop is checked
  if (ready == 0) emu.advance();
  if (sfd >= 0) fds.pop_back();  // accepted at the top of the next pass
  if (fds[0].revents & POLLIN) {
    if (const int cfd = accept_one(lfd); cfd >= 0) {
      emu.clients.push_back(std::make_unique<Client>());
      emu.clients.back()->fd = cfd;
    }
  }
  for (size_t i = fds.size() - 1; i >= 1; --i)
    if (!serve(emu, *emu.clients[i - 1], fds[i].revents)) drop(emu, i - 1);
  release_due(emu);  // the answers just scheduled go out now
  for (size_t i = emu.clients.size(); i-- > 0;)
    if (!flush(*emu.clients[i])) drop(emu, i);
  if (emu.drop_others_of != -2) {
    for (size_t i = emu.clients.size(); i-- > 0;)
      if (emu.clients[i]->fd != emu.drop_others_of) drop(emu, i);
    emu.drop_others_of = -2;
  }
}

}  // namespace

int main(int argc, char **argv) {
  Options o;
  Emulator emu;
  if (const int rc = parse_options(argc, argv, o); rc >= 0) return rc;
  if (const int rc = build(o, emu); rc >= 0) return rc;
  const int lfd = listen_on(o.port);
  if (lfd < 0) return 1;
  const int sfd = o.state_port >= 0 ? listen_on(o.state_port) : -1;
  if (o.state_port >= 0 && sfd < 0) return 1;
  std::printf("listening on 127.0.0.1:%d\n", o.port);
  if (sfd >= 0) std::printf("state stream on 127.0.0.1:%d\n", o.state_port);
  std::fflush(stdout);

  struct sigaction sa {};
  sa.sa_handler = [](int) { g_stop = 1; };
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  while (!g_stop) run_once(emu, lfd, sfd);
  for (size_t i = emu.clients.size(); i-- > 0;) drop(emu, i);
  for (int fd : emu.stream_clients) ::close(fd);
  if (sfd >= 0) ::close(sfd);
  ::close(lfd);
  if (emu.log) std::fclose(emu.log);
  return 0;
}
