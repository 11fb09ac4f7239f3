// The bridge plugin (through the C ABI, loaded with dlopen) against aubo_emulator, started and stopped by each
// test on a free loopback port. Faults are injected through the emulator's control request; the emulator's log
// of every motion target and stop it received is read back to check the limits, the collisions and the stops.
#include <dlfcn.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <aacher/env.h>
#include <aacher/plugin.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <future>
#include <map>
#include <new>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "capsules.hpp"
#include "controller.hpp"
#include "plugin_support.hpp"
#include "rpc.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The time a timing bound allows on top of the bridge's own deadlines (scheduling, the emulator's replies):
// three times as much in a sanitizer build (SLACK_SCALE, from CMake's AACHER_SANITIZE).
double slack(double s) { return SLACK_SCALE * s; }

// The emulator as a child process; its port is read from the first line it prints (with --state-port, the
// stream's port from the second).
struct Emulator {
  pid_t pid = -1;
  int port = 0, state_port = 0;
  std::string log;
  explicit Emulator(const std::vector<std::string> &extra = {}) {
    static int counter = 0;
    log = "/tmp/aacher_bridge_test_" + std::to_string(getpid()) + "_" + std::to_string(counter++) + ".log";
    int out[2];
    if (pipe(out) != 0) return;
    std::vector<std::string> args = {AUBO_EMULATOR, "--port", "0", "--log", log};
    args.insert(args.end(), extra.begin(), extra.end());
    pid = fork();
    if (pid == 0) {
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char *> argv;
      for (auto &a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    std::string line;
    const bool stream = std::find(extra.begin(), extra.end(), "--state-port") != extra.end();
    auto lines = [&line] { return std::count(line.begin(), line.end(), '\n'); };
    const auto start = Clock::now();
    while (seconds_since(start) < slack(10) && lines() < (stream ? 2 : 1)) {
      pollfd p{out[0], POLLIN, 0};
      if (poll(&p, 1, 100) <= 0) continue;
      char c[256];
      const ssize_t n = read(out[0], c, sizeof c);
      if (n <= 0) break;
      line.append(c, static_cast<size_t>(n));
    }
    close(out[0]);
    const std::string prefix = "listening on 127.0.0.1:", stream_prefix = "\nstate stream on 127.0.0.1:";
    if (line.rfind(prefix, 0) == 0) port = std::atoi(line.c_str() + prefix.size());
    if (const size_t at = line.find(stream_prefix); stream && at != std::string::npos)
      state_port = std::atoi(line.c_str() + at + stream_prefix.size());
  }
  ~Emulator() {
    if (pid > 0) {
      kill(pid, SIGTERM);
      waitpid(pid, nullptr, 0);
    }
    std::remove(log.c_str());
  }
  void inject(const std::string &fault, int value = 1, int count = -1) {
    inject_params({{"fault", fault}, {"value", value}, {"count", count}});
  }
  // The next `count` answers to `method` carry `result`.
  void inject_result(const std::string &method, const nlohmann::json &result, int count = -1) {
    inject_params({{"fault", "result"}, {"method", method}, {"result", result}, {"count", count}});
  }
  void inject_params(const nlohmann::json &params) {
    aacher::bridge::RpcClient c;
    c.connect("127.0.0.1", port, 2);
    c.call("emulator.injectFault", params, 2);
  }
  // Every motion target and stop the emulator received: kind ("servo", "move", "stop"), 6 joints (a stop: where
  // the arm stopped), its answer code.
  struct Target {
    std::string kind;
    std::array<double, 6> q;
    int code;
  };
  std::vector<Target> targets() const {
    std::vector<Target> t;
    std::ifstream in(log);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream s(line);
      Target x;
      s >> x.kind;
      for (double &v : x.q) s >> v;
      s >> x.code;
      if (s) t.push_back(x);
    }
    return t;
  }
  size_t count(const std::string &kind) const {
    const auto t = targets();
    return static_cast<size_t>(std::count_if(t.begin(), t.end(), [&](const Target &x) { return x.kind == kind; }));
  }
  size_t stops() const { return count("stop"); }
  nlohmann::json status() const {
    aacher::bridge::RpcClient c;
    c.connect("127.0.0.1", port, 2);
    return c.call("emulator.status", nlohmann::json::array(), 2);
  }
  // Waits up to `within` s for a log line of `kind`; the seconds it took, or -1.
  double wait_for(const std::string &kind, double within) const {
    const auto t0 = Clock::now();
    while (seconds_since(t0) < within) {
      if (count(kind) > 0) return seconds_since(t0);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return -1;
  }
};

// The lock file of the bridge's claim on the arm at 127.0.0.1:port (its README, "One driver per arm"); a test
// whose driver was killed removes it.
std::string lock_file(int port) {
  const char *run = std::getenv("XDG_RUNTIME_DIR");
  const std::string dir = run && *run == '/' ? run : "/tmp";
  return dir + "/aacher-aubo-127.0.0.1-" + std::to_string(port) + ".lock";
}

const test_support::Library &plugin() { return test_support::library(BRIDGE_PLUGIN); }

using test_support::Overrides;

struct Env {
  aacher_env *env = nullptr;
  std::string error;
  std::vector<float> obs = std::vector<float>(8), ag = std::vector<float>(4), dg = std::vector<float>(4);
  float *bufs[3] = {obs.data(), ag.data(), dg.data()};
  aacher_step_result r{};
  std::string info;

  // Settings as a host resolves them, with `port` and the overrides.
  Env(const std::string &id, int port, Overrides o = {}) {
    const aacher_descriptor *d = plugin().descriptor(id);
    if (!d) {
      error = "no descriptor " + id;
      return;
    }
    o.insert_or_assign("port", port);
    // A step's requests get 1 s, not the control period, unless a test sets it: these tests share a loaded
    // machine, where five round trips can take longer than 0.1 s. The budget's own test sets it.
    o.emplace("step_budget_s", 1.0);
    const test_support::Settings settings(d, o);
    env = static_cast<aacher_env *>(test_support::create(plugin(), id, settings, &error));
  }
  ~Env() {
    if (env) env->destroy(env);
  }
  aacher_status reset(uint64_t seed = 1) {
    const aacher_status s = env->reset(env, seed, bufs);
    error = s == AACHER_OK ? "" : env->last_error(env);
    return s;
  }
  aacher_status step(std::array<float, 4> a) {
    const aacher_status s = env->step(env, a.data(), bufs, &r);
    error = s == AACHER_OK ? "" : env->last_error(env);
    info = r.info ? r.info : "";
    return s;
  }
  // The host's stop (AACHER_INTERRUPT_EXTENSION), as its signal watcher calls it; false when not offered.
  bool interrupt() {
    const auto *t = static_cast<const aacher_interrupt *>(env->get_extension(env, AACHER_INTERRUPT_EXTENSION));
    if (!t || !t->interrupt) return false;
    t->interrupt(env);
    return true;
  }
  double distance() const {
    double s = 0;
    for (int j = 0; j < 4; ++j) s += (ag[j] - dg[j]) * (ag[j] - dg[j]);
    return std::sqrt(s);
  }
};

// Every target the emulator got is inside [lo, hi] on the driven joints and 0 on the held wrist joints.
void expect_targets_inside(const Emulator &emu, double lo = -1.7, double hi = 1.7) {
  for (const auto &t : emu.targets()) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(t.q[k], lo - 1e-12) << t.kind << " joint " << k;
      EXPECT_LE(t.q[k], hi + 1e-12) << t.kind << " joint " << k;
    }
    EXPECT_EQ(t.q[4], 0.0);
    EXPECT_EQ(t.q[5], 0.0);
  }
}

TEST(Bridge, ReachesTheFixedGoalWithAProportionalPolicy) {
  Emulator emu;
  ASSERT_GT(emu.port, 0);
  Env e("AuboReachFixed", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  EXPECT_FLOAT_EQ(e.dg[0], -0.503f);
  const double d0 = e.distance();
  int steps = 0;
  do {
    std::array<float, 4> a{};
    for (int j = 0; j < 4; ++j) a[j] = std::clamp(-0.5f * e.obs[4 + j] / 0.05f, -1.7f, 1.7f);
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    ++steps;
  } while (!e.r.truncated);
  EXPECT_EQ(steps, 50) << e.info;
  EXPECT_TRUE(e.info.empty()) << e.info;
  EXPECT_GT(d0, 1.0);
  EXPECT_LT(e.distance(), 0.1);
  EXPECT_EQ(e.r.success, 1);
  EXPECT_FLOAT_EQ(e.r.reward, -static_cast<float>(e.distance()));
  EXPECT_GE(emu.count("servo"), 50u);
  expect_targets_inside(emu);
}

// After the fault is cleared, the next reset reconnects and the arm moves again, every target inside the limits.
void expect_recovery_after_clear(Env &e, Emulator &emu, const std::array<float, 4> &a) {
  emu.inject("clear");
  ASSERT_EQ(e.reset(5), AACHER_OK) << e.error;
  for (int t = 0; t < 3; ++t) {
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    EXPECT_FALSE(e.r.truncated) << e.info;
  }
  expect_targets_inside(emu);
}

struct FaultCase {
  const char *name, *fault;
  int value, count;
  const char *reason;  // expected in info's reason
  bool blocks_reset;   // the fault persists: reset must refuse until it is cleared
};

void PrintTo(const FaultCase &c, std::ostream *os) { *os << c.name; }

class BridgeFault : public ::testing::TestWithParam<FaultCase> {};

TEST_P(BridgeFault, StopsReportsTheReasonAndRecoversAtTheNextReset) {
  const FaultCase &c = GetParam();
  Emulator emu;
  ASSERT_GT(emu.port, 0);
  // The deadline is slack-scaled: under the sanitizers even a 2 MiB line can take longer than 0.2 s to arrive.
  const double deadline = slack(0.2);
  Env e("AuboReach", emu.port, {{"request_timeout_s", deadline}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(3), AACHER_OK) << e.error;
  const std::array<float, 4> a = {0.5f, -0.5f, 0.5f, -0.5f};
  for (int t = 0; t < 3; ++t) {
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    ASSERT_FALSE(e.r.truncated) << e.info;
  }
  const size_t stops_before = emu.stops();
  emu.inject(c.fault, c.value, c.count);
  const auto t0 = Clock::now();
  ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
  const double took = seconds_since(t0);
  EXPECT_TRUE(e.r.truncated);
  // The stop reached the controller: on the link, or after a communication fault on a fresh one.
  EXPECT_GT(emu.stops(), stops_before) << "no stopJoint after " << c.name << ": " << e.info;
  std::printf("[ stop     ] %s: %zu stopJoint received, step took %.3f s\n", c.name, emu.stops() - stops_before, took);
  EXPECT_NE(e.info.find("\"reason\""), std::string::npos) << e.info;
  EXPECT_NE(e.info.find(c.reason), std::string::npos) << e.info;
  // One deadline for the failing request, one for the stop (stop_timeout_s 0.5), one control period: never a hang.
  EXPECT_LT(took, deadline + 0.5 + 0.05 + slack(0.3)) << e.info;
  EXPECT_NE(e.step(a), AACHER_OK);  // the episode is over
  if (c.blocks_reset) {
    const auto t1 = Clock::now();
    EXPECT_NE(e.reset(4), AACHER_OK);
    EXPECT_NE(e.error.find(c.reason), std::string::npos) << e.error;
    EXPECT_LT(seconds_since(t1), slack(2.0));
  }
  expect_recovery_after_clear(e, emu, a);
}

const FaultCase kFaults[] = {
    {"drop_connection", "drop_connection", 1, 1, "connection closed", false},
    {"stop_answering", "stop_answering", 1, 1, "no answer within", false},
    {"delay", "delay_ms", 1000, 1, "no answer within", false},  // longer than the (slack-scaled) deadline
    {"protective_stop", "protective_stop", 1, 1, "ProtectiveStop", true},
    {"estop", "estop", 1, 1, "SystemEmergencyStop", true},
    {"controller_fault", "fault_mode", 1, 1, "Fault", true},
    {"servo_over_limit", "servo_error", -5, -1, "position or speed over limit", false},
    {"servo_not_in_servo_mode", "servo_error", -13, -1, "not in servo mode", false},
    {"servo_not_running", "servo_error", -1, -1, "robot not running", false},
    {"servo_queue_full_persists", "servo_error", 2, -1, "queue full", false},
    {"servo_busy_persists", "servo_error", 3, -1, "busy", false},
    {"garbage", "garbage", 1, 1, "not a JSON object", false},
    {"huge_line", "huge_line", 1, 1, "longer than", false},
    {"wrong_id", "wrong_id", 1, 1, "expected", false},
    {"wrong_type", "wrong_type", 1, 1, "expected", false},
};
INSTANTIATE_TEST_SUITE_P(Faults, BridgeFault, ::testing::ValuesIn(kFaults),
                         [](const auto &info) { return std::string(info.param.name); });

// The optional state-stream watchdog (state_port, watchdog_s): a stream that stalls stops the arm within the
// watchdog time plus one period, the episode ends truncated with the reason, a reset refuses to move while the
// stream stays silent, and after the stream is back the next reset reconnects it. A stall shorter than the
// watchdog time is tolerated.
TEST(Bridge, AStalledStateStreamStopsTheArmAndRecoversAtTheNextReset) {
  Emulator emu({"--state-port", "0"});
  ASSERT_GT(emu.port, 0);
  ASSERT_GT(emu.state_port, 0);
  Env e("AuboReach", emu.port, {{"state_port", emu.state_port}, {"watchdog_s", 0.15}, {"connect_timeout_s", 0.5}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(3), AACHER_OK) << e.error;
  const std::array<float, 4> a = {0.5f, -0.5f, 0.5f, -0.5f};
  for (int t = 0; t < 4; ++t) {
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    ASSERT_FALSE(e.r.truncated) << e.info;
  }
  emu.inject("stall_stream", 60);  // shorter than watchdog_s: not a fault
  for (int t = 0; t < 3; ++t) {
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    ASSERT_FALSE(e.r.truncated) << e.info;
  }
  const size_t sent_before = emu.count("servo"), stops_before = emu.stops();
  emu.inject("stall_stream", 0);  // silent until clear
  const auto t0 = Clock::now();
  int steps = 0;
  while (!e.r.truncated && steps < 10) {
    ASSERT_EQ(e.step(a), AACHER_OK) << e.error;
    ++steps;
  }
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("state stream stale: no sample for"), std::string::npos) << e.info;
  EXPECT_NE(e.info.find("(watchdog_s 0.15)"), std::string::npos) << e.info;
  // Stopped while waiting out the second period after the stall (0.15 s without samples at 0.1 s per step):
  // at most two targets went out after it, and the stop came within watchdog_s + the stop's deadline.
  EXPECT_LE(steps, 2);
  EXPECT_LE(emu.count("servo"), sent_before + 2);
  EXPECT_GT(emu.stops(), stops_before);
  EXPECT_LT(seconds_since(t0), 0.15 + 0.5 + slack(0.1));
  EXPECT_NE(e.step(a), AACHER_OK);  // the episode is over
  const auto t1 = Clock::now();
  EXPECT_NE(e.reset(4), AACHER_OK);
  EXPECT_NE(e.error.find("state stream"), std::string::npos) << e.error;
  EXPECT_NE(e.error.find("no sample within"), std::string::npos) << e.error;
  EXPECT_LT(seconds_since(t1), slack(1.5));
  expect_recovery_after_clear(e, emu, a);
}

TEST(Bridge, QueueFullOnceIsRetriedWithinTheDeadline) {
  Emulator emu;
  Env e("AuboReach", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  emu.inject("servo_error", 2, 1);
  ASSERT_EQ(e.step({1, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_FALSE(e.r.truncated) << e.info;
  const auto t = emu.targets();
  ASSERT_GE(t.size(), 2u);
  EXPECT_EQ(t[t.size() - 2].code, 2);
  EXPECT_EQ(t.back().code, 0);
  EXPECT_EQ(t[t.size() - 2].q, t.back().q);
}

TEST(Bridge, AStepFasterThanTheVelocityLimitIsRefusedBeforeSending) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"speed_fraction", 0.3}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  const size_t before = emu.count("servo");
  ASSERT_EQ(e.step({0.2f, 0, 0, 0}), AACHER_OK) << e.error;  // 0.2 rad/s: allowed
  EXPECT_FALSE(e.r.truncated) << e.info;
  ASSERT_EQ(e.step({1.7f, 0, 0, 0}), AACHER_OK) << e.error;  // 1.7 rad/s > 0.3 * 2.5964
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("velocity limit: joint 1"), std::string::npos) << e.info;
  EXPECT_EQ(emu.count("servo"), before + 1);  // only the allowed step reached the controller
  EXPECT_EQ(emu.stops(), 1u);
}

TEST(Bridge, TargetsAreClippedToTheConfiguredLimits) {
  Emulator emu;
  const std::vector<double> upper = {0.3, 1.7, 1.7, 1.7};
  Env e("AuboReach", emu.port, {{"upper", upper}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  for (int t = 0; t < 12; ++t) {
    ASSERT_EQ(e.step({1.7f, 0, 0, 0}), AACHER_OK) << e.error;
    ASSERT_FALSE(e.r.truncated) << e.info;
  }
  expect_targets_inside(emu, -1.7, 1.7);
  double highest = -10;
  for (const auto &t : emu.targets()) {
    EXPECT_LE(t.q[0], 0.3);
    highest = std::max(highest, t.q[0]);
  }
  EXPECT_DOUBLE_EQ(highest, 0.3);
  EXPECT_NEAR(e.obs[0], 0.3, 0.05);
}

TEST(Bridge, DryRunReadsStateButSendsNoMotion) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"dry_run", true}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  for (int t = 0; t < 5; ++t) ASSERT_EQ(e.step({1.7f, 1.7f, 1.7f, 1.7f}), AACHER_OK) << e.error;
  EXPECT_TRUE(emu.targets().empty());
  for (int j = 0; j < 4; ++j) EXPECT_EQ(e.obs[j], 0.0f);
  emu.inject("protective_stop");  // still gated on the modes
  ASSERT_EQ(e.step({0, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("ProtectiveStop"), std::string::npos) << e.info;
  EXPECT_TRUE(emu.targets().empty());  // not even a stop: nothing was set in motion
}

TEST(Bridge, NoControllerGivesAClearErrorWithinTheConnectTimeout) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);  // a port that was free a moment ago
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr *>(&a), sizeof a), 0);
  getsockname(fd, reinterpret_cast<sockaddr *>(&a), &len);
  close(fd);
  Env e("AuboReach", ntohs(a.sin_port), {{"connect_timeout_s", 0.5}});
  ASSERT_TRUE(e.env) << e.error;
  const auto t0 = Clock::now();
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
  EXPECT_NE(e.error.find("cannot connect to 127.0.0.1:"), std::string::npos) << e.error;
  EXPECT_LT(seconds_since(t0), 0.5 + slack(1.0));
}

// A peer that accepts and then streams bytes without ever ending a line: the line cap ends it, not memory.
TEST(Bridge, APeerThatNeverEndsALineIsCutOff) {
  const int lfd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  ASSERT_EQ(bind(lfd, reinterpret_cast<sockaddr *>(&a), sizeof a), 0);
  ASSERT_EQ(listen(lfd, 1), 0);
  getsockname(lfd, reinterpret_cast<sockaddr *>(&a), &len);
  const pid_t pid = fork();
  if (pid == 0) {
    const int c = accept(lfd, nullptr, nullptr);
    std::string junk(65536, '\x7f');
    for (int k = 0; k < 200; ++k)
      if (send(c, junk.data(), junk.size(), MSG_NOSIGNAL) <= 0) break;
    _exit(0);
  }
  close(lfd);
  Env e("AuboReach", ntohs(a.sin_port), {{"request_timeout_s", 2.0}});
  ASSERT_TRUE(e.env) << e.error;
  const auto t0 = Clock::now();
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
  EXPECT_NE(e.error.find("longer than 1048576 bytes"), std::string::npos) << e.error;
  EXPECT_LT(seconds_since(t0), 2.0 + slack(0.5));
  kill(pid, SIGTERM);
  waitpid(pid, nullptr, 0);
}

// The host steps episodes_per_cycle instances at once; only one may drive the arm.
TEST(Bridge, OnlyOneInstanceDrivesAnArmAtATime) {
  Emulator emu;
  Overrides short_episodes{{"max_steps", 2}};
  Env a("AuboReach", emu.port, short_episodes), b("AuboReach", emu.port, short_episodes);
  ASSERT_TRUE(a.env && b.env) << a.error << b.error;
  ASSERT_EQ(a.reset(), AACHER_OK) << a.error;
  EXPECT_EQ(b.reset(), AACHER_IO_ERROR);
  EXPECT_NE(b.error.find("in an episode of another instance"), std::string::npos) << b.error;
  ASSERT_EQ(a.step({0, 0, 0, 0}), AACHER_OK) << a.error;
  ASSERT_EQ(a.step({0, 0, 0, 0}), AACHER_OK) << a.error;
  ASSERT_TRUE(a.r.truncated);  // the episode is over: the arm is free
  ASSERT_EQ(b.reset(), AACHER_OK) << b.error;
  ASSERT_EQ(b.step({0, 0, 0, 0}), AACHER_OK) << b.error;
}

TEST(Bridge, BadSettingsAreRefusedWithTheField) {
  Env e("AuboReach", 1, {{"lower", {0.5, -1.7, -1.7, -1.7}}, {"upper", {0.2, 1.7, 1.7, 1.7}}});
  EXPECT_FALSE(e.env);
  EXPECT_NE(e.error.find("'lower'/'upper'"), std::string::npos) << e.error;
  Env d("AuboReach", 1, {{"driven_joints", {0, 1, 1, 3}}});
  EXPECT_FALSE(d.env);
  EXPECT_NE(d.error.find("driven_joints"), std::string::npos) << d.error;
}

// ---- Collisions, the lead bound, stops outside steps, reply ranges, the robot's name -------------------------

// The capsule model of the bridge and the Simbody env, for the tests' own verdicts (the held wrist joints at 0).
std::string collision_of(const std::array<double, 6> &q) {
  static const aacher::aubo::ArmCollisions model(AACHER_AUBO_URDF, {0, 1, 2, 3});
  return model.at(q);
}

std::array<double, 6> arm_of(const std::vector<float> &q4) { return {q4[0], q4[1], q4[2], q4[3], 0, 0}; }

// About 15 % of [-1.7, 1.7]^4 puts the arm into the floor: over 25 resets with random goals and starts, no goal
// the bridge reports and no start it moves the arm to is in collision, nor any point of the move's path.
TEST(Bridge, RandomGoalsAndStartsAreCollisionFree) {
  Emulator emu({"--collisions", "off"});  // the check is the test's, not the emulator's protective stop
  Overrides o{{"max_steps", 1}, {"start", "random"}};
  Env e("AuboReach", emu.port, o);
  ASSERT_TRUE(e.env) << e.error;
  for (uint64_t seed = 1; seed <= 25; ++seed) {
    ASSERT_EQ(e.reset(seed), AACHER_OK) << e.error;
    EXPECT_EQ(collision_of(arm_of(e.dg)), "") << "goal of seed " << seed;
    ASSERT_EQ(e.step({0, 0, 0, 0}), AACHER_OK) << e.error;
  }
  const auto t = emu.targets();
  std::array<double, 6> from{};  // the emulator's arm starts at 0
  size_t moves = 0;
  for (const auto &x : t) {
    EXPECT_EQ(collision_of(x.q), "") << x.kind;
    if (x.kind != "move") continue;
    ++moves;
    for (int i = 1; i <= 50; ++i) {
      std::array<double, 6> p{};
      for (int k = 0; k < 6; ++k) p[k] = from[k] + (x.q[k] - from[k]) * i / 50.0;
      EXPECT_EQ(collision_of(p), "") << "move path, step " << i;
    }
    from = x.q;
  }
  EXPECT_EQ(moves, 25u);
}

// A fixed goal inside the floor is refused at reset, before anything moves.
TEST(Bridge, ACollidingFixedGoalIsRefusedBeforeMotion) {
  Emulator emu;
  Env e("AuboReachFixed", emu.port, {{"goal", {0, 1.6, -1.6, 0}}});
  ASSERT_TRUE(e.env) << e.error;
  EXPECT_EQ(e.reset(), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(e.error.find("setting 'goal' puts the arm in collision: "), std::string::npos) << e.error;
  EXPECT_NE(e.error.find("with floor"), std::string::npos) << e.error;
  EXPECT_EQ(emu.count("move") + emu.count("servo"), 0u);
}

// Driving the upper arm forward and the forearm down runs the wrist into the floor: the set-point that would touch
// is refused before it is sent, the episode ends with the Simbody env's reason, and the arm is stopped.
TEST(Bridge, ASetPointInCollisionEndsTheEpisodeBeforeItIsSent) {
  Emulator emu;
  Env e("AuboReachFixed", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  int steps = 0;
  while (!e.r.truncated && steps < 40) {
    ASSERT_EQ(e.step({0, 1.7f, -1.7f, 0}), AACHER_OK) << e.error;
    ++steps;
  }
  EXPECT_LT(steps, 40);
  EXPECT_NE(e.info.find("collision: "), std::string::npos) << e.info;
  EXPECT_NE(e.info.find("with floor (set-point refused)"), std::string::npos) << e.info;
  for (const auto &t : emu.targets()) EXPECT_EQ(collision_of(t.q), "") << t.kind;
  EXPECT_EQ(emu.count("servo"), static_cast<size_t>(steps - 1));
  EXPECT_EQ(emu.stops(), 1u);
  ASSERT_EQ(e.reset(2), AACHER_OK) << e.error;  // nothing latched: the next episode runs
}

// A blocked arm (servoJoint accepted, the arm does not move): the set-point never runs more than max_lead_rad ahead
// of the measured joints, so the following error stays bounded; the episode goes on.
TEST(Bridge, TheSetPointStaysWithinMaxLeadOfABlockedArm) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"max_lead_rad", 0.15}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  const std::vector<float> start = e.obs;
  emu.inject("freeze_arm");
  for (int t = 0; t < 10; ++t) {  // 10 full actions: 0.85 rad of set-point without the bound
    ASSERT_EQ(e.step({1.7f, 1.7f, -1.7f, 1.7f}), AACHER_OK) << e.error;
    ASSERT_FALSE(e.r.truncated) << e.info;
  }
  double lead = 0;
  for (const auto &t : emu.targets())
    if (t.kind == "servo")
      for (int k = 0; k < 4; ++k) lead = std::max(lead, std::fabs(t.q[k] - start[k]));
  EXPECT_NEAR(lead, 0.15, 1e-6);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(e.obs[j], start[j]);  // the arm did not move
}

// A reset whose move to the start never arrives (the arm is blocked) fails after move_timeout_s, and the arm is
// stopped before the link is closed: moveJoint may still be running.
TEST(Bridge, AResetThatFailsDuringTheMoveStopsTheArm) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"move_timeout_s", 0.3}, {"start", "random"}});
  ASSERT_TRUE(e.env) << e.error;
  emu.inject("freeze_arm");
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
  EXPECT_NE(e.error.find("did not reach the start within move_timeout_s"), std::string::npos) << e.error;
  EXPECT_EQ(emu.count("move"), 1u);
  EXPECT_EQ(emu.stops(), 1u);
  const auto t = emu.targets();
  EXPECT_EQ(t.back().kind, "stop");
}

// The host's interrupt (its SIGTERM watcher, from another thread) ends a reset that waits for a blocked arm (up
// to move_timeout_s 30) at once: the arm is stopped, the reset fails, and every later call fails with nothing sent.
TEST(Bridge, AnInterruptEndsAResetWaitingForTheArm) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"move_timeout_s", 30.0}, {"start", "random"}});
  ASSERT_TRUE(e.env) << e.error;
  emu.inject("freeze_arm");
  auto reset = std::async(std::launch::async, [&e] { return e.reset(); });
  ASSERT_GE(emu.wait_for("move", slack(5)), 0) << "the reset sent no moveJoint";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // waiting for the arm
  const auto t0 = Clock::now();
  ASSERT_TRUE(e.interrupt()) << "the bridge offers no " AACHER_INTERRUPT_EXTENSION;
  ASSERT_EQ(reset.wait_for(std::chrono::seconds(5)), std::future_status::ready) << "the reset went on";
  EXPECT_EQ(reset.get(), AACHER_IO_ERROR);
  EXPECT_LT(seconds_since(t0), slack(0.2)) << "the stop is confirmed at once: not move_timeout_s, not its deadline";
  EXPECT_NE(e.error.find("interrupted"), std::string::npos) << e.error;
  EXPECT_EQ(emu.stops(), 1u);
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
  EXPECT_NE(e.error.find("reset: interrupted"), std::string::npos) << e.error;
  EXPECT_EQ(emu.count("move"), 1u);
  EXPECT_EQ(emu.stops(), 1u);
}

// Interrupted while a step waits for a controller that stopped answering (request_timeout_s 5): the step fails
// within the stop's own deadline (stop_timeout_s 0.3, old link and a fresh one) instead of the request's, and the
// stops reach the controller.
TEST(Bridge, AnInterruptEndsAStepWaitingForTheController) {
  Emulator emu;
  Env e("AuboReach", emu.port,
        {{"request_timeout_s", 5.0}, {"step_budget_s", 10.0}, {"stop_timeout_s", 0.3}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  emu.inject("stop_answering");
  auto step = std::async(std::launch::async, [&e] { return e.step({0.5f, 0, 0, 0}); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = Clock::now();
  ASSERT_TRUE(e.interrupt());
  ASSERT_EQ(step.wait_for(std::chrono::seconds(10)), std::future_status::ready);
  EXPECT_EQ(step.get(), AACHER_IO_ERROR);
  const double took = seconds_since(t0);
  EXPECT_LT(took, 0.3 + slack(0.15));
  EXPECT_NE(e.error.find("step: interrupted"), std::string::npos) << e.error;
  EXPECT_GE(emu.stops(), 1u);
  EXPECT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_IO_ERROR);
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
}

// An interrupt between two calls: the next call stops the arm and fails; destroying the env then sends nothing.
TEST(Bridge, TheCallAfterAnInterruptStopsTheArmAndFails) {
  Emulator emu;
  {
    Env e("AuboReach", emu.port);
    ASSERT_TRUE(e.env) << e.error;
    ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
    ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
    ASSERT_TRUE(e.interrupt());
    const size_t servos = emu.count("servo");
    EXPECT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_IO_ERROR);
    EXPECT_NE(e.error.find("step: interrupted"), std::string::npos) << e.error;
    EXPECT_EQ(emu.count("servo"), servos);
    EXPECT_EQ(emu.stops(), 1u);
  }
  EXPECT_EQ(emu.stops(), 1u);
}

// The stop keeps its own deadline (stop_timeout_s, one reconnect included) on a controller that stops answering:
// the step takes the failed request's deadline plus the stop's, and both stops (old link, fresh link) arrive.
TEST(Bridge, TheStopKeepsItsDeadlineOnASilentController) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"request_timeout_s", 0.2}, {"stop_timeout_s", 0.3}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  emu.inject("stop_answering");
  const auto t0 = Clock::now();
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  const double took = seconds_since(t0);
  EXPECT_TRUE(e.r.truncated);
  EXPECT_GT(took, 0.2 + 0.3 - 0.02);
  EXPECT_LT(took, 0.2 + 0.3 + slack(0.15));
  EXPECT_EQ(emu.stops(), 2u);
}

// Integer replies are read as 64-bit and range checked: 2^32 + 8 is not Running, and a servo code of 2^32 is not
// "accepted" (both would be after narrowing to int). Each ends the episode with the reason, and the arm is stopped.
TEST(Bridge, WideIntegerRepliesAreRefusedNotNarrowed) {
  struct Case {
    const char *method;
    nlohmann::json value;
    const char *reason;
  };
  const Case cases[] = {
      {"rob1.RobotState.getRobotModeType", 4294967304ll, "getRobotModeType: 4294967304 is out of range [-1, 10]"},
      {"rob1.RobotState.getSafetyModeType", -4294967295ll, "getSafetyModeType: -4294967295 is out of range [0, 9]"},
      {"rob1.MotionControl.servoJoint", 4294967296ll, "servoJoint: 4294967296 is out of range"},
      {"rob1.MotionControl.servoJoint", 18446744073709551615ull, "servoJoint: 18446744073709551615 is out of range"},
  };
  for (const Case &c : cases) {
    Emulator emu;
    Env e("AuboReach", emu.port);
    ASSERT_TRUE(e.env) << e.error;
    ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
    emu.inject_result(c.method, c.value, 1);
    ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
    EXPECT_TRUE(e.r.truncated) << c.method;
    EXPECT_NE(e.info.find(c.reason), std::string::npos) << e.info;
    EXPECT_EQ(emu.stops(), 1u) << c.method;
  }
}

TEST(Bridge, IntegerRepliesKeepTheirRange) {
  using aacher::bridge::integer_in;
  EXPECT_EQ(integer_in(nlohmann::json(8), "m", -1, 10), 8);
  EXPECT_EQ(integer_in(nlohmann::json(-1), "m", -1, 10), -1);
  EXPECT_EQ(integer_in(nlohmann::json(-13), "c", INT32_MIN, INT32_MAX), -13);
  EXPECT_THROW(integer_in(nlohmann::json(4294967304ull), "m", -1, 10), aacher::bridge::RpcError);
  EXPECT_THROW(integer_in(nlohmann::json(-2), "m", -1, 10), aacher::bridge::RpcError);
  EXPECT_THROW(integer_in(nlohmann::json(2147483648ll), "c", INT32_MIN, INT32_MAX), aacher::bridge::RpcError);
  EXPECT_THROW(integer_in(nlohmann::json(1.5), "c", INT32_MIN, INT32_MAX), aacher::bridge::RpcError);
  EXPECT_THROW(integer_in(nlohmann::json("8"), "c", INT32_MIN, INT32_MAX), aacher::bridge::RpcError);
}

// ARCS scopes robot calls by the robot's name from getRobotNames and answers modes by name; the bridge follows
// whatever name the controller reports, and reads the names.
TEST(Bridge, UsesTheRobotNameTheControllerReports) {
  Emulator emu({"--robot-name", "arm7"});
  Env e("AuboReachFixed", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({1, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_FALSE(e.r.truncated) << e.info;
  EXPECT_EQ(emu.count("servo"), 1u);
  emu.inject_result("arm7.RobotState.getSafetyModeType", "ReducedMode", 1);  // moving in ReducedMode is allowed
  ASSERT_EQ(e.step({1, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_FALSE(e.r.truncated) << e.info;
  emu.inject_result("arm7.RobotState.getSafetyModeType", "SafeguardStop", 1);
  ASSERT_EQ(e.step({1, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_NE(e.info.find("safety mode SafeguardStop (6)"), std::string::npos) << e.info;
  EXPECT_EQ(emu.stops(), 1u);
}

// The state stream this bridge reads is the emulator's, not AUBO's RTDE: port 0 (30010) is refused, not guessed.
TEST(Bridge, TheRtdePortIsRefusedForTheStateStream) {
  Env e("AuboReach", 1, {{"state_port", 0}});
  EXPECT_FALSE(e.env);
  EXPECT_NE(e.error.find("'state_port' 0"), std::string::npos) << e.error;
}


// ---- The host's ends, deadlines against a talking peer, one driver per arm, acceleration, replies --------------

// Runs f in a thread; when it has not returned within `within` s, runs unblock (which must make f return) and
// says so. For the tests of deadlines, so that a hang fails the test instead of stalling it.
template <class F, class G>
bool returns_within(double within, F f, G unblock) {
  auto done = std::async(std::launch::async, f);
  if (done.wait_for(std::chrono::duration<double>(within)) == std::future_status::ready) return true;
  unblock();
  done.wait();
  return false;
}

// The bridge driven from a child process that is SIGKILLed mid-episode (as a host that is killed): nothing in the
// process can stop the arm. Returns the seconds from the kill until the emulator logged `kind`, or -1.
double seconds_until_stopped_after_kill(Emulator &emu, const Overrides &o, const std::string &kind) {
  int ready[2];
  if (pipe(ready) != 0) return -1;
  const pid_t pid = fork();
  if (pid == 0) {
    close(ready[0]);
    Env e("AuboReach", emu.port, o);
    if (!e.env || e.reset() != AACHER_OK) _exit(2);
    for (int t = 0;; ++t) {
      if (e.step({t % 2 ? 0.3f : -0.3f, 0, 0, 0}) != AACHER_OK || e.r.truncated) _exit(3);
      if (t == 3 && write(ready[1], "x", 1) != 1) _exit(4);
    }
  }
  close(ready[1]);
  pollfd p{ready[0], POLLIN, 0};
  char c = 0;
  const bool stepping = poll(&p, 1, 10000) == 1 && read(ready[0], &c, 1) == 1;
  close(ready[0]);
  kill(pid, SIGKILL);
  const auto t0 = Clock::now();
  waitpid(pid, nullptr, 0);
  std::remove(lock_file(emu.port).c_str());  // left by the killed driver (unlocked: the kernel dropped its lock)
  if (!stepping) return -1;
  const double found = emu.wait_for(kind, 3.0);
  return found < 0 ? -1 : seconds_since(t0);
}

// A host killed mid-episode (SIGKILL, a crash): the controller's servo timeout, which the emulator models with
// --servo-timeout-periods, stops the arm and leaves servo mode; no target arrives after it.
TEST(Bridge, AKilledHostIsStoppedByTheControllersServoTimeout) {
  Emulator emu({"--servo-timeout-periods", "5"});
  ASSERT_GT(emu.port, 0);
  const Overrides o{{"max_steps", 1000}, {"controller_watchdog_s", 0.0}};  // no watchdog
  const double took = seconds_until_stopped_after_kill(emu, o, "timeout");
  std::printf("[ killed   ] the servo timeout stopped the arm %.3f s after the kill\n", took);
  ASSERT_GE(took, 0) << "no servo timeout logged";
  EXPECT_LT(took, 5 * 0.1 + slack(0.2));  // 5 periods after the last servoJoint
  const auto t = emu.targets();
  EXPECT_EQ(t.back().kind, "timeout");
  EXPECT_FALSE(emu.status()["servo_mode"].get<bool>());
}

// The same with the controller's watchdog (RegisterControl.setWatchDog, action STOP), which the bridge arms in
// reset and feeds every step: it fires controller_watchdog_s after the last step, with no servo timeout at all.
TEST(Bridge, AKilledHostIsStoppedByTheControllersWatchdog) {
  Emulator emu;
  ASSERT_GT(emu.port, 0);
  const Overrides o{{"max_steps", 1000}, {"controller_watchdog_s", 0.5}};
  const double took = seconds_until_stopped_after_kill(emu, o, "watchdog");
  std::printf("[ killed   ] the watchdog stopped the arm %.3f s after the kill\n", took);
  ASSERT_GE(took, 0) << "no watchdog logged";
  EXPECT_LT(took, 0.5 + slack(0.2));
  const auto t = emu.targets();
  EXPECT_EQ(t.back().kind, "watchdog");
  EXPECT_EQ(t.back().code, 2);  // STOP
  EXPECT_FALSE(emu.status()["servo_mode"].get<bool>());
}

// A host that stops stepping but lives on (a hang, a debugger) finds its next step refused: the watchdog has
// stopped the arm in the meantime, and the step says why instead of sending a set-point.
TEST(Bridge, AStepAfterTheWatchdogFiredEndsTheEpisode) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"controller_watchdog_s", 0.3}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  ASSERT_FALSE(e.r.truncated) << e.info;
  ASSERT_GE(emu.wait_for("watchdog", 2.0), 0);
  const size_t sent = emu.count("servo");
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("controller_watchdog_s 0.3"), std::string::npos) << e.info;
  EXPECT_EQ(emu.count("servo"), sent);
}

// A normal episode end leaves servo mode (the next step is not due: a reset comes first, after the host's
// updates) and disarms the watchdog; destroying the env then has nothing to stop.
TEST(Bridge, ANormalEpisodeEndLeavesServoMode) {
  Emulator emu;
  {
    Env e("AuboReach", emu.port, {{"max_steps", 3}, {"controller_watchdog_s", 0.3}});
    ASSERT_TRUE(e.env) << e.error;
    ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
    EXPECT_TRUE(emu.status()["servo_mode"].get<bool>());
    do {
      ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
    } while (!e.r.truncated);
    EXPECT_TRUE(e.info.empty()) << e.info;
    EXPECT_FALSE(emu.status()["servo_mode"].get<bool>());
    const auto t = emu.targets();
    EXPECT_EQ(t.back().kind, "exit_servo");
    std::this_thread::sleep_for(std::chrono::milliseconds(500));  // past the watchdog's timeout: it was disarmed
    EXPECT_EQ(emu.count("watchdog"), 0u);
    ASSERT_EQ(e.reset(2), AACHER_OK) << e.error;  // the next episode enters servo mode again
    ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
    EXPECT_FALSE(e.r.truncated) << e.info;
    do {
      ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
    } while (!e.r.truncated);
  }
  EXPECT_EQ(emu.stops(), 0u);
}

// A controller that keeps talking (a line "x" over and over, or valid answers with another id) cannot hold a
// deadline open: stop(0.2) returns within 0.3 s, and a step within its deadlines.
TEST(Bridge, DeadlinesHoldAgainstAControllerThatKeepsTalking) {
  for (int chatter : {0, 1}) {
    {
      Emulator emu;
      aacher::bridge::Controller ctl;
      ctl.connect("127.0.0.1", emu.port, 2, 0.2);
      emu.inject("chatter", chatter);
      std::string why;
      double took = -1;
      const bool returned = returns_within(
          3.0,
          [&] {
            const auto t0 = Clock::now();
            why = ctl.stop(0.2);
            took = seconds_since(t0);
          },
          [&] { emu.inject("clear"); });
      ASSERT_TRUE(returned) << "stop(0.2) still waiting after 3 s (chatter " << chatter << ")";
      EXPECT_LT(took, 0.2 + slack(0.1)) << "chatter " << chatter;
      EXPECT_FALSE(why.empty());  // never confirmed
    }
    Emulator emu;
    Env e("AuboReach", emu.port, {{"stop_timeout_s", 0.2}});
    ASSERT_TRUE(e.env) << e.error;
    ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
    emu.inject("chatter", chatter);
    double took = -1;
    aacher_status s = AACHER_OK;
    const bool returned = returns_within(
        3.0,
        [&] {
          const auto t0 = Clock::now();
          s = e.step({0.5f, 0, 0, 0});
          took = seconds_since(t0);
        },
        [&] { emu.inject("clear"); });
    ASSERT_TRUE(returned) << "the step still waiting after 3 s (chatter " << chatter << ")";
    EXPECT_EQ(s, AACHER_OK) << e.error;
    EXPECT_TRUE(e.r.truncated);
    EXPECT_NE(e.info.find("\"reason\""), std::string::npos) << e.info;
    EXPECT_LT(took, 0.2 + 0.1 + slack(0.1)) << "chatter " << chatter << ": " << e.info;
  }
}

// Two processes on one arm (mpirun, sweep --jobs, a Slurm array over a bridge config): the second is refused at
// reset, naming the arm and the process that holds it; once that process is gone (even SIGKILLed), the arm is free.
TEST(Bridge, ASecondProcessCannotDriveTheArm) {
  Emulator emu;
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    close(ready[0]);
    Env e("AuboReach", emu.port, {{"max_steps", 2}});
    if (!e.env || e.reset() != AACHER_OK) _exit(2);
    // The claim lasts as long as the env, not only the episode: a driver between episodes keeps the arm.
    while (!e.r.truncated)
      if (e.step({0, 0, 0, 0}) != AACHER_OK) _exit(3);
    if (write(ready[1], "x", 1) != 1) _exit(4);
    pause();
    _exit(0);
  }
  close(ready[1]);
  pollfd p{ready[0], POLLIN, 0};
  char c = 0;
  ASSERT_TRUE(poll(&p, 1, 10000) == 1 && read(ready[0], &c, 1) == 1) << "the first driver did not start";
  close(ready[0]);
  Env e("AuboReach", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  EXPECT_EQ(e.reset(), AACHER_IO_ERROR);
  const std::string arm = "127.0.0.1:" + std::to_string(emu.port);
  EXPECT_NE(e.error.find("the arm at " + arm + " is claimed by process " + std::to_string(pid)), std::string::npos)
      << e.error;
  EXPECT_NE(e.error.find(lock_file(emu.port)), std::string::npos) << e.error;
  EXPECT_EQ(emu.count("servo"), 2u);  // only the first driver's episode
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({0, 0, 0, 0}), AACHER_OK) << e.error;
}

// The set-point's acceleration is bounded by max_acceleration: alternating full actions (17 rad/s^2 unbounded)
// and the catch-up after a blocked arm is released (from rest to full speed in one period: 8.5 rad/s^2) stay
// within it. While the lead bound holds the set-point to a blocked arm, only the controller's limit holds.
TEST(Bridge, TheSetPointsAccelerationIsBounded) {
  Emulator emu;
  {
    Env e("AuboReach", emu.port, {{"max_acceleration", 5.0}, {"max_lead_rad", 0.15}});
    ASSERT_TRUE(e.env) << e.error;
    ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
    const auto steps = [&](int n, std::array<float, 4> a, bool alternate) {
      for (int t = 0; t < n; ++t) {
        const float sign = alternate && t % 2 ? -1.f : 1.f;
        ASSERT_EQ(e.step({sign * a[0], sign * a[1], sign * a[2], sign * a[3]}), AACHER_OK) << e.error;
        ASSERT_FALSE(e.r.truncated) << e.info;
      }
    };
    steps(6, {1.7f, -1.7f, 1.7f, 0}, true);
    const size_t alternated = emu.count("servo");
    emu.inject("freeze_arm");
    steps(4, {1.7f, 0, 0, 0}, false);
    const size_t frozen = emu.count("servo");
    emu.inject("clear");
    steps(5, {1.7f, 0, 0, 0}, false);
    std::vector<std::array<double, 6>> q;  // the start (the move's target), then every set-point
    for (const auto &t : emu.targets())
      if (t.kind == "move" || t.kind == "servo") q.push_back(t.q);
    ASSERT_EQ(q.size(), emu.count("servo") + 1);
    const double T = 0.1;
    for (size_t i = 1; i < q.size(); ++i)
      for (int k = 0; k < 4; ++k) {
        const double v = (q[i][k] - q[i - 1][k]) / T, v0 = i >= 2 ? (q[i - 1][k] - q[i - 2][k]) / T : 0.0;
        const double acc = std::fabs(v - v0) / T;
        EXPECT_LE(acc, k < 3 ? 31.104877758314785 : 20.73625684294463) << "set-point " << i << " joint " << k;
        if (i <= alternated || i > frozen) {
          EXPECT_LE(acc, 5.0 + 1e-6) << "set-point " << i << " joint " << k;
        }
      }
  }
  // A bound above the controller's own limit (RobotConfig.getJointMaxAccelerations) is refused at reset.
  Env high("AuboReach", emu.port, {{"max_acceleration", 40.0}});
  ASSERT_TRUE(high.env) << high.error;
  EXPECT_EQ(high.reset(), AACHER_INVALID_ARGUMENT);
  EXPECT_NE(high.error.find("setting 'max_acceleration' 40 is above the controller's limit 31.1 rad/s^2 of joint 1"),
            std::string::npos)
      << high.error;
}

// A link the controller dropped between episodes is reconnected once at the next reset: the episode runs.
TEST(Bridge, ALinkDroppedBetweenEpisodesIsReconnectedAtReset) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"max_steps", 2}});
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  while (!e.r.truncated) ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  emu.inject("drop_connection");  // closes every other client: the bridge's link
  ASSERT_EQ(e.reset(2), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_FALSE(e.r.truncated) << e.info;
}

// A reason cut inside a UTF-8 character (a reply quoted to 80 bytes) is still written as valid JSON in the info:
// the step ends truncated with it and the arm is stopped, instead of the step failing.
TEST(Bridge, AReasonWithAMultiByteCharacterAtTheCutIsValidJson) {
  Emulator emu;
  Env e("AuboReach", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  // Quoted, the reply's 80th byte is the first of the two of "é".
  emu.inject_result("rob1.RobotState.getJointPositions", std::string(78, 'a') + "\xc3\xa9 and more", 1);
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_TRUE(e.r.truncated);
  const nlohmann::json info = nlohmann::json::parse(e.info, nullptr, false);
  ASSERT_TRUE(info.is_object()) << e.info;
  EXPECT_NE(info["reason"].get<std::string>().find("getJointPositions: expected 6 numbers"), std::string::npos);
  EXPECT_EQ(emu.stops(), 1u);
}

// A stop the controller refuses (stopJoint answers non-zero) is not taken as done: it is retried within
// stop_timeout_s until one is accepted.
TEST(Bridge, ARefusedStopIsRetried) {
  Emulator emu;
  Env e("AuboReach", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  emu.inject("stop_error", 1, 2);
  emu.inject("servo_error", -5, 1);
  const auto t0 = Clock::now();
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_LT(seconds_since(t0), 0.5 + 0.1 + slack(0.1));
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("position or speed over limit"), std::string::npos) << e.info;
  std::vector<int> codes;
  for (const auto &t : emu.targets())
    if (t.kind == "stop") codes.push_back(t.code);
  EXPECT_EQ(codes, (std::vector<int>{1, 1, 0}));
}

// The controller requests of one step share one control period: a controller that answers each in 30 ms (five
// requests: 150 ms of a 100 ms period) ends the episode with that reason, and the arm is stopped.
TEST(Bridge, AStepWhoseRequestsOverrunTheControlPeriodEndsTheEpisode) {
  Emulator emu;
  Env e("AuboReach", emu.port, {{"step_budget_s", 0.0}});  // 0: the control period
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  ASSERT_FALSE(e.r.truncated) << e.info;
  emu.inject("delay_ms", 30);
  ASSERT_EQ(e.step({0.5f, 0, 0, 0}), AACHER_OK) << e.error;
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("step time budget"), std::string::npos) << e.info;
  EXPECT_NE(e.info.find("control_period 0.1 s"), std::string::npos) << e.info;
  EXPECT_GE(emu.stops(), 1u);
}

// Joint limits come from the robot description (robots/aubo_i5/aubo_i5.urdf: +-3.04 rad), and a fixed goal must
// lie inside [lower, upper]: a setting outside is refused when the env is made, naming it, the value and the limit.
TEST(Bridge, JointLimitsComeFromTheRobotDescription) {
  Env upper("AuboReach", 1, {{"upper", {3.05, 1.7, 1.7, 1.7}}});
  EXPECT_FALSE(upper.env);
  EXPECT_NE(
      upper.error.find("setting 'upper': 3.05 for joint 0 (shoulder_joint) is outside its URDF limits [-3.04, 3.04]"),
      std::string::npos)
      << upper.error;
  Env lower("AuboReachFixed", 1, {{"lower", {-1.7, -1.7, -3.045, -1.7}}});
  EXPECT_FALSE(lower.env);
  EXPECT_NE(lower.error.find("setting 'lower': -3.045 for joint 2 (foreArm_joint)"), std::string::npos) << lower.error;
  Env held("AuboReach", 1, {{"driven_joints", {0, 1, 2, 4}}, {"upper", {1.7, 1.7, 1.7, 3.05}}});
  EXPECT_FALSE(held.env);
  EXPECT_NE(held.error.find("for joint 3 (wrist2_joint)"), std::string::npos) << held.error;
  Env goal("AuboReachFixed", 1, {{"goal", {0, 0, 2.0, 0}}});
  EXPECT_FALSE(goal.env);
  EXPECT_NE(goal.error.find("setting 'goal': 2 is outside [lower, upper] of joint 2"), std::string::npos) << goal.error;
  Env ok("AuboReach", 1, {{"lower", {-3.04, -3.04, -3.04, -3.04}}, {"upper", {3.04, 3.04, 3.04, 3.04}}});
  EXPECT_TRUE(ok.env) << ok.error;
}

#if !BRIDGE_TEST_SANITIZED
// operator new, replaced for this program (the dlopen'd plugin's allocations included), can be told to fail once:
// an allocation failure is an exception that step() does not expect.
std::atomic<bool> g_fail_next_allocation{false};
#endif

}  // namespace

#if !BRIDGE_TEST_SANITIZED
// Not inlined: the compiler would otherwise pair its own knowledge of new with the free below and warn.
[[gnu::noinline]] void *operator new(std::size_t n) {
  if (g_fail_next_allocation.exchange(false)) throw std::bad_alloc();
  if (void *p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
[[gnu::noinline]] void operator delete(void *p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void *p, std::size_t) noexcept { std::free(p); }
#endif

namespace {

// An exception step() does not expect (here: an allocation fails) still stops the arm and ends the episode with
// the reason in the info, instead of escaping with the arm in servo mode.
TEST(Bridge, AnUnexpectedErrorInAStepStopsTheArm) {
#if BRIDGE_TEST_SANITIZED
  GTEST_SKIP() << "replaces operator new, which the sanitizers' runtime provides";
#else
  Emulator emu;
  Env e("AuboReach", emu.port);
  ASSERT_TRUE(e.env) << e.error;
  ASSERT_EQ(e.reset(), AACHER_OK) << e.error;
  g_fail_next_allocation = true;
  const aacher_status s = e.step({0.5f, 0, 0, 0});
  EXPECT_FALSE(g_fail_next_allocation.load()) << "nothing was allocated";
  EXPECT_EQ(s, AACHER_OK) << e.error;
  EXPECT_TRUE(e.r.truncated);
  EXPECT_NE(e.info.find("unexpected error: std::bad_alloc"), std::string::npos) << e.info;
  EXPECT_EQ(emu.stops(), 1u);
#endif
}

}  // namespace
