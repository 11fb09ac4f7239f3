#include "rpc.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <system_error>

namespace aacher::bridge {
namespace {

using Clock = std::chrono::steady_clock;

int ms_left(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left < 0 ? 0 : static_cast<int>(left);
}

Clock::time_point after(double s) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

}  // namespace

Interrupt::Interrupt() : fd_(::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK)) {
  if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "eventfd");
}

Interrupt::~Interrupt() { ::close(fd_); }

void Interrupt::raise() noexcept {
  raised_.store(true);
  const uint64_t one = 1;
  (void)!::write(fd_, &one, sizeof one);  // non-blocking; the count stays above 0, so the fd stays readable
}

void Interrupt::check() const {
  if (raised()) throw Interrupted("interrupted: the host asked the env to stop");
}

void Interrupt::sleep_until(Clock::time_point t) const {
  for (;;) {
    check();
    const auto left = std::chrono::duration_cast<std::chrono::nanoseconds>(t - Clock::now()).count();
    if (left <= 0) return;
    const timespec ts{static_cast<time_t>(left / 1000000000), static_cast<long>(left % 1000000000)};
    pollfd p{fd_, POLLIN, 0};
    ::ppoll(&p, 1, &ts, nullptr);
  }
}

RpcClient::~RpcClient() { close(); }

void RpcClient::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buf_.clear();
  broken_ = skipping_long_ = false;
}

void RpcClient::fail(const std::string &what) {
  broken_ = true;
  throw RpcError(peer_ + ": " + what);
}

void RpcClient::fail_timeout(const std::string &what) {
  broken_ = true;
  throw RpcTimeout(peer_ + ": " + what);
}

void RpcClient::fail_interrupted(const std::string &method) {
  broken_ = true;  // a request may be in flight: its answer would be taken for the next one's
  throw Interrupted(peer_ + ": " + method + ": interrupted: the host asked the env to stop");
}

namespace {

// A connected TCP socket (non-blocking, TCP_NODELAY) to host:port within timeout_s, or RpcError (Interrupted
// when wake_fd, if >= 0, becomes readable first).
int open_tcp(const std::string &host, int port, double timeout_s, int wake_fd) {
  const std::string peer = host + ":" + std::to_string(port);
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICHOST;  // no DNS lookup: it has no deadline
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw RpcError("host '" + host + "' is not a numeric IPv4 address");
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    freeaddrinfo(res);
    throw RpcError(std::string("socket: ") + std::strerror(errno));
  }
  const int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  freeaddrinfo(res);
  if (rc != 0 && errno != EINPROGRESS) {
    const int e = errno;
    ::close(fd);
    throw RpcError("cannot connect to " + peer + ": " + std::strerror(e));
  }
  if (rc != 0) {
    pollfd p[2] = {{fd, POLLOUT, 0}, {wake_fd, POLLIN, 0}};  // poll ignores a negative fd
    const int n = ::poll(p, 2, static_cast<int>(timeout_s * 1000));
    int err = 0;
    socklen_t len = sizeof err;
    if (p[1].revents & POLLIN) {
      ::close(fd);
      throw Interrupted("connecting to " + peer + ": interrupted: the host asked the env to stop");
    }
    if (n <= 0) {
      ::close(fd);
      throw RpcError("cannot connect to " + peer + ": no answer within " + std::to_string(timeout_s) + " s");
    }
    getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) {
      ::close(fd);
      throw RpcError("cannot connect to " + peer + ": " + std::strerror(err));
    }
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);  // small requests, latency matters
  return fd;
}

// Appends what arrives on fd before the deadline to buf: kData, kTimeout, kClosed (by the peer), kFailed (errno
// says why) or kInterrupted (wake_fd, if >= 0, became readable). Retries on EINTR/EAGAIN.
enum class Read { kData, kTimeout, kClosed, kFailed, kInterrupted };
Read receive(int fd, std::string &buf, Clock::time_point deadline, int wake_fd) {
  for (;;) {
    pollfd p[2] = {{fd, POLLIN, 0}, {wake_fd, POLLIN, 0}};
    const int ready = ::poll(p, 2, ms_left(deadline));
    if (ready > 0 && (p[1].revents & POLLIN)) return Read::kInterrupted;
    if (ready == 0) return Read::kTimeout;
    if (ready < 0 && errno == EINTR) continue;
    char chunk[65536];
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    // A reset is the peer closing while a request of ours was unread: closed, as an orderly close is.
    if (n == 0 || (n < 0 && errno == ECONNRESET)) return Read::kClosed;
    if (n < 0) return Read::kFailed;
    buf.append(chunk, static_cast<size_t>(n));
    return Read::kData;
  }
}

}  // namespace

void RpcClient::connect(const std::string &host, int port, double timeout_s) {
  attach(open_tcp(host, port, timeout_s, wake_fd()), host + ":" + std::to_string(port));
}

void RpcClient::attach(int fd, const std::string &peer) {
  close();
  peer_ = peer;
  fd_ = fd;
}

void RpcClient::send_request(const std::string &method, const nlohmann::json &params, int64_t id,
                             double timeout_s) {
  const auto deadline = after(timeout_s);
  const nlohmann::json req = {{"jsonrpc", "2.0"}, {"id", id}, {"method", method}, {"params", params}};
  const std::string out = req.dump() + "\n";
  for (size_t sent = 0; sent < out.size();) {
    pollfd p[2] = {{fd_, POLLOUT, 0}, {wake_fd(), POLLIN, 0}};
    const int ready = Clock::now() >= deadline ? 0 : ::poll(p, 2, ms_left(deadline));
    if (ready > 0 && (p[1].revents & POLLIN)) fail_interrupted(method);
    if (ready <= 0) fail_timeout(method + ": could not send within " + std::to_string(timeout_s) + " s");
    const ssize_t n = ::send(fd_, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
    if (n <= 0) fail(method + ": send failed: " + std::strerror(errno));
    sent += static_cast<size_t>(n);
  }
}

// The next complete line before the deadline (false: none came; a line already received is still returned after
// it). The deadline holds however many bytes arrive. skip_long: an over-long line is dropped instead of failing
// the link.
bool RpcClient::next_line(const std::string &method, std::string &line, Clock::time_point deadline, bool skip_long) {
  const std::string too_long = method + ": answer line longer than " + std::to_string(kMaxLine) + " bytes";
  for (;;) {
    if (const size_t nl = buf_.find('\n'); nl != std::string::npos) {
      const bool drop = skipping_long_ || nl > kMaxLine;
      if (drop && !skip_long) fail(too_long);
      line = buf_.substr(0, drop ? 0 : nl);
      buf_.erase(0, nl + 1);
      skipping_long_ = false;
      if (!drop) return true;
      continue;
    }
    if (buf_.size() > kMaxLine) {
      if (!skip_long) fail(too_long);
      buf_.clear();  // the rest of this line is dropped as it arrives
      skipping_long_ = true;
    }
    if (Clock::now() >= deadline) return false;
    const Read r = receive(fd_, buf_, deadline, wake_fd());
    if (r == Read::kInterrupted) fail_interrupted(method);
    if (r == Read::kTimeout) return false;
    if (r == Read::kClosed) fail(method + ": connection closed by the controller");
    if (r == Read::kFailed) fail(method + ": receive failed: " + std::strerror(errno));
  }
}

nlohmann::json RpcClient::result_of(const std::string &method, const nlohmann::json &ans) {
  if (const auto e = ans.find("error"); e != ans.end()) {
    std::string msg = e->dump();
    if (e->is_object() && e->contains("message") && (*e)["message"].is_string()) msg = (*e)["message"];
    throw RemoteError(peer_ + ": " + method + " refused: " + msg);
  }
  const auto r = ans.find("result");
  if (r == ans.end()) fail(method + ": the answer has neither result nor error");
  return *r;
}

nlohmann::json RpcClient::call(const std::string &method, const nlohmann::json &params, double timeout_s) {
  if (fd_ < 0) throw RpcError(peer_ + ": not connected");
  if (broken_) throw RpcError(peer_ + ": " + method + ": the link failed before; reconnect first");
  if (interrupt_) interrupt_->check();
  const auto deadline = after(timeout_s);
  const int64_t id = next_id_++;
  send_request(method, params, id, timeout_s);
  std::string line;
  if (!next_line(method, line, deadline, false))
    fail_timeout(method + ": no answer within " + std::to_string(timeout_s) + " s");
  const nlohmann::json ans = nlohmann::json::parse(line, nullptr, false);
  if (ans.is_discarded() || !ans.is_object()) fail(method + ": the answer is not a JSON object");
  const auto idit = ans.find("id");
  if (idit == ans.end() || !idit->is_number_integer() || idit->get<int64_t>() != id)
    fail(method + ": the answer has id " + (idit == ans.end() ? std::string("(none)") : idit->dump()) +
         ", expected " + std::to_string(id));
  return result_of(method, ans);
}

nlohmann::json RpcClient::call_skipping(const std::string &method, const nlohmann::json &params, double timeout_s) {
  if (fd_ < 0) throw RpcError(peer_ + ": not connected");
  const auto deadline = after(timeout_s);
  const int64_t id = next_id_++;
  send_request(method, params, id, timeout_s);
  for (std::string line;;) {  // the clock ends it, not the lines: a peer can send other ones without end
    if (Clock::now() >= deadline || !next_line(method, line, deadline, true))
      fail_timeout(method + ": no answer within " + std::to_string(timeout_s) + " s");
    const nlohmann::json ans = nlohmann::json::parse(line, nullptr, false);
    if (ans.is_discarded() || !ans.is_object()) continue;
    const auto idit = ans.find("id");
    if (idit != ans.end() && idit->is_number_integer() && idit->get<int64_t>() == id) return result_of(method, ans);
  }
}

StateStream::~StateStream() { close(); }

void StateStream::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buf_.clear();
}

void StateStream::connect(const std::string &host, int port, double timeout_s) {
  attach(open_tcp(host, port, timeout_s, interrupt_ ? interrupt_->fd() : -1),
         "state stream " + host + ":" + std::to_string(port));
}

void StateStream::attach(int fd, const std::string &peer) {
  close();
  peer_ = peer;
  fd_ = fd;
  samples_ = 0;
}

void StateStream::fail(const std::string &what) {
  close();
  throw RpcError(peer_ + ": " + what);
}

int StateStream::pump(double wait_s) {
  if (fd_ < 0) throw RpcError(peer_ + ": not connected");
  const auto deadline = after(wait_s);
  int got = 0;
  for (bool first = true;; first = false) {
    // Every complete line is one sample: a JSON object with "q", 6 numbers.
    for (size_t nl; (nl = buf_.find('\n')) != std::string::npos;) {
      const nlohmann::json s = nlohmann::json::parse(buf_.substr(0, nl), nullptr, false);
      buf_.erase(0, nl + 1);
      const auto q = s.is_object() ? s.find("q") : s.end();
      if (s.is_discarded() || !s.is_object() || q == s.end() || !q->is_array() || q->size() != 6)
        fail("a sample is not a JSON object with \"q\": 6 joint positions");
      last_ = Clock::now();
      ++samples_;
      ++got;
    }
    if (buf_.size() > kMaxLine) fail("a line longer than " + std::to_string(kMaxLine) + " bytes");
    if (!first && Clock::now() >= deadline) return got;  // one read at least: what is there now
    const Read r = receive(fd_, buf_, deadline, interrupt_ ? interrupt_->fd() : -1);
    if (r == Read::kInterrupted) throw Interrupted(peer_ + ": interrupted: the host asked the env to stop");
    if (r == Read::kTimeout) return got;
    if (r == Read::kClosed) fail("closed by the controller");
    if (r == Read::kFailed) fail(std::string("receive failed: ") + std::strerror(errno));
  }
}

double StateStream::age_s() const {
  return samples_ == 0 ? INFINITY : std::chrono::duration<double>(Clock::now() - last_).count();
}

}  // namespace aacher::bridge
