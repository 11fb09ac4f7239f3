// Env plugin `aubo_bridge`: AuboReach and AuboReachFixed (the ids of simbody_aubo) on an AUBO controller over its
// JSON-RPC interface (README.md). Every goal, start and set-point is checked before anything is sent.
#include <aacher/plugin.hpp>
#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "arcs.hpp"
#include "aubo_reach.hpp"
#include "capsules.hpp"
#include "controller.hpp"
#include "rpc.hpp"

namespace {

using aacher::aubo::ArmJoints;
using aacher::aubo_reach::Joints;
using aacher::bridge::BudgetError;
using aacher::bridge::Interrupted;
using aacher::bridge::RemoteError;
using aacher::bridge::RpcError;
using aacher::bridge::StateStream;
using Clock = std::chrono::steady_clock;
namespace arcs = aacher::aubo::arcs;
namespace P = aacher::sdk;

constexpr int kDriven = aacher::aubo_reach::kGoalDim;  // joints the task drives
constexpr int kArm = aacher::aubo::kArmJoints;         // joints of the arm
// The named variable the controller's watchdog watches (RegisterControl), and its actions.
const char *const kWatchdogKey = "aacher_bridge_alive";
constexpr int kWatchdogNone = 0, kWatchdogStop = 2;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One arm, one driver across processes (mpirun, sweep --jobs N and Slurm arrays over a bridge config start
// several): an exclusive flock on the lock file aacher-aubo-HOST-PORT.lock in $XDG_RUNTIME_DIR (when that is an
// absolute path of a folder) or /tmp, opened without following links, mode 0600, holding the holder's pid. Taken
// at the first reset of an instance in this process, held until the last such instance is destroyed (between
// episodes too), so a second process is refused at its first reset. The kernel drops it when the holder dies,
// however it dies; the holder that releases it removes the file.
class ProcessClaims {
 public:
  static void acquire(const std::string &key, const std::string &file_name) {
    std::lock_guard<std::mutex> lock(mutex());
    auto &held = table();
    if (const auto it = held.find(key); it != held.end()) {
      if (it->second.pid == ::getpid()) {
        ++it->second.users;
        return;
      }
      ::close(it->second.fd);  // inherited over fork: the parent's claim, not this process's
      held.erase(it);
    }
    const std::string path = lock_dir() + "/" + file_name;
    const auto refuse = [&](const std::string &why) {
      return P::Error(AACHER_IO_ERROR, "reset: cannot claim the arm at " + key + ": lock file " + path + ": " + why);
    };
    for (int attempt = 0;; ++attempt) {
      const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0600);
      if (fd < 0) throw refuse(std::strerror(errno));
      struct stat opened {};
      if (::fstat(fd, &opened) != 0 || !S_ISREG(opened.st_mode)) {
        ::close(fd);
        throw refuse("not a regular file");
      }
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        const int e = errno;
        char pid[32] = "";
        const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
        pid[n > 0 ? n : 0] = 0;
        pid[std::strcspn(pid, "\n")] = 0;
        ::close(fd);
        if (e != EWOULDBLOCK) throw refuse(std::strerror(e));
        throw P::Error(AACHER_IO_ERROR, "reset: the arm at " + key + " is claimed by process " +
                                            (*pid ? std::string(pid) : std::string("(pid not yet written)")) +
                                            " (lock file " + path + "): one process drives an arm; mpirun, "
                                            "sweep --jobs N and Slurm arrays over a bridge config start several");
      }
      // The holder before may have removed the file after this open: the lock counts only on the file at the path.
      struct stat named {};
      if (::lstat(path.c_str(), &named) != 0 || named.st_ino != opened.st_ino || named.st_dev != opened.st_dev) {
        ::close(fd);
        if (attempt < 10) continue;
        throw refuse("replaced while it was being locked");
      }
      const std::string pid = std::to_string(::getpid()) + "\n";
      if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        const int e = errno;
        ::close(fd);
        throw refuse(std::strerror(e));
      }
      held[key] = {fd, 1, ::getpid(), path};
      return;
    }
  }

  static void release(const std::string &key) {
    std::lock_guard<std::mutex> lock(mutex());
    auto &held = table();
    const auto it = held.find(key);
    if (it == held.end() || it->second.pid != ::getpid() || --it->second.users > 0) return;
    ::unlink(it->second.path.c_str());  // while locked: a process waiting on this file then tries again
    ::close(it->second.fd);
    held.erase(it);
  }

 private:
  struct Held {
    int fd;
    int users;  // instances of this process that claimed it
    pid_t pid;  // the process that took it
    std::string path;
  };
  static std::string lock_dir() {
    const char *run = std::getenv("XDG_RUNTIME_DIR");
    struct stat st {};
    if (run && run[0] == '/' && ::stat(run, &st) == 0 && S_ISDIR(st.st_mode)) return run;
    return "/tmp";
  }
  static std::mutex &mutex() {
    static std::mutex m;
    return m;
  }
  static std::map<std::string, Held> &table() {
    static std::map<std::string, Held> t;
    return t;
  }
};

// Within one process, one episode at a time per arm: the controllers ("host:port") that an instance of this
// process is running an episode on. The host steps several env instances at once when
// train.episodes_per_cycle > 1; two of them servoing one arm would interleave their set-points, so the second
// reset is refused instead.
class ArmClaims {
 public:
  static bool claim(const std::string &key) {
    std::lock_guard<std::mutex> lock(mutex());
    return set().insert(key).second;
  }
  static void release(const std::string &key) {
    std::lock_guard<std::mutex> lock(mutex());
    set().erase(key);
  }

 private:
  static std::mutex &mutex() {
    static std::mutex m;
    return m;
  }
  static std::set<std::string> &set() {
    static std::set<std::string> s;
    return s;
  }
};

// A fault that ends the episode: the reason goes to info.
struct Fault {
  std::string reason;
};

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// The settings, checked: a bad one is an std::invalid_argument naming it.
struct Config {
  std::string host, key, lock_name, start, urdf;  // key: "host:port", the arm's name in the claims
  int port = arcs::kRpcPort, state_port = -1;  // state_port -1: no state stream, no watchdog
  double request_timeout = 0.2, connect_timeout = 2, move_timeout = 30, stop_timeout = 0.5, speed_fraction = 0.8,
         period = 0.1, step_budget = 0.1, watchdog_s = 0.1, max_lead = 0.2, max_u = 1.7, max_acceleration = 10,
         controller_watchdog_s = 0.5;  // 0: off
  bool dry_run = false, collisions = true;
  uint32_t max_steps = 50;
  aacher::sdk::DistanceReward reward{kDriven, true, 0.1};
  Joints lo{}, hi{}, home{}, goal{};
  std::array<int, kDriven> driven{};
  ArmJoints velocity_limit{};  // rad/s, by arm joint, from the robot description
};

int resolve_port(int64_t port) {
  if (port != 0) return static_cast<int>(port);
  const char *p = std::getenv("AACHER_AUBO_PORT");  // 0: this variable, else the controller's default
  if (!p) return arcs::kRpcPort;
  char *end = nullptr;
  const long v = std::strtol(p, &end, 10);
  if (!*p || *end || v < 1 || v > 65535)
    throw std::invalid_argument(std::string("AACHER_AUBO_PORT='") + p + "' is not a port number 1..65535");
  return static_cast<int>(v);
}

std::vector<double> four(const P::Settings &s, const char *key) {
  std::vector<double> v = s.get_list(key);
  if (v.size() != kDriven)
    throw std::invalid_argument(std::string("setting '") + key + "' needs 4 values, got " + std::to_string(v.size()));
  return v;
}

// The robot description's joint of arm joint k (its name in aubo::kArmJointNames), with position and velocity
// limits, else std::invalid_argument naming the file.
const aacher::robots::Joint &urdf_joint(const aacher::robots::RobotModel &model, int k) {
  const int i = model.joint_index(aacher::aubo::kArmJointNames[k]);
  if (i < 0) throw std::invalid_argument(model.source_file + ": no joint '" + aacher::aubo::kArmJointNames[k] + "'");
  const aacher::robots::Joint &joint = model.joints[i];
  if (!joint.has_limits || !(joint.velocity > 0))
    throw std::invalid_argument(model.source_file + ": joint '" + joint.name + "' has no position or velocity limit");
  return joint;
}

// lower/upper inside the robot description's limits of each driven joint; the velocity limits from it too.
void check_against_urdf(const aacher::robots::RobotModel &model, Config &c) {
  for (int k = 0; k < kArm; ++k) c.velocity_limit[k] = urdf_joint(model, k).velocity;
  for (int j = 0; j < kDriven; ++j) {
    const aacher::robots::Joint &joint = urdf_joint(model, c.driven[j]);
    for (const auto &[key, v] : {std::pair<const char *, double>{"lower", c.lo[j]}, {"upper", c.hi[j]}})
      if (v < joint.lower || v > joint.upper)
        throw std::invalid_argument(std::string("setting '") + key + "': " + fmt(v) + " for joint " +
                                    std::to_string(j) + " (" + joint.name + ") is outside its URDF limits [" +
                                    fmt(joint.lower) + ", " + fmt(joint.upper) + "] (" + model.source_file + ")");
  }
}

void read_joint_lists(const P::Settings &s, bool fixed_goal, Config &c) {
  const auto lo = four(s, "lower"), hi = four(s, "upper"), dj = four(s, "driven_joints"), home = four(s, "home");
  for (int j = 0; j < kDriven; ++j) {
    c.lo[j] = lo[j];
    c.hi[j] = hi[j];
    if (!(c.lo[j] < c.hi[j]))
      throw std::invalid_argument("settings 'lower'/'upper': joint " + std::to_string(j) + " has lower " +
                                  fmt(c.lo[j]) + " >= upper " + fmt(c.hi[j]));
    if (dj[j] != std::floor(dj[j]) || dj[j] < 0 || dj[j] >= kArm)
      throw std::invalid_argument("setting 'driven_joints': " + fmt(dj[j]) + " is not an arm joint index 0..5");
    c.driven[j] = static_cast<int>(dj[j]);
    for (int k = 0; k < j; ++k)
      if (c.driven[k] == c.driven[j])
        throw std::invalid_argument("setting 'driven_joints': joint " + std::to_string(c.driven[j]) + " twice");
    c.home[j] = home[j];
    if (c.home[j] < c.lo[j] || c.home[j] > c.hi[j])
      throw std::invalid_argument("setting 'home': " + fmt(c.home[j]) + " is outside [lower, upper] of joint " +
                                  std::to_string(j));
  }
  if (fixed_goal) {
    const auto g = four(s, "goal");
    for (int j = 0; j < kDriven; ++j) {
      c.goal[j] = g[j];
      if (c.goal[j] < c.lo[j] || c.goal[j] > c.hi[j])
        throw std::invalid_argument("setting 'goal': " + fmt(c.goal[j]) + " is outside [lower, upper] of joint " +
                                    std::to_string(j) + ": a goal the set-points cannot reach");
    }
  }
}

// The robot description the limits (and the collision model) come from.
aacher::robots::RobotModel load_model(const P::Settings &s) {
  const std::string urdf = s.get_string("urdf");
  try {
    return aacher::robots::load_urdf(urdf);
  } catch (const std::exception &e) {
    throw P::Error(AACHER_IO_ERROR, "setting 'urdf' = '" + urdf + "': " + e.what());
  }
}

Config read_config(const P::Settings &s, bool fixed_goal, const aacher::robots::RobotModel &model) {
  Config c;
  c.host = s.get_string("host");
  c.port = resolve_port(s.get_int("port"));
  // The lock file's name: the numeric address as inet_ntop writes it, so one arm has one name.
  in_addr addr{};
  char canonical[INET_ADDRSTRLEN] = "";
  const bool numeric = ::inet_pton(AF_INET, c.host.c_str(), &addr) == 1 &&
                       ::inet_ntop(AF_INET, &addr, canonical, sizeof canonical) != nullptr;
  const std::string host = numeric ? canonical : c.host;
  c.key = host + ":" + std::to_string(c.port);
  c.lock_name = "aacher-aubo-" + host + "-" + std::to_string(c.port) + ".lock";
  c.state_port = static_cast<int>(s.get_int("state_port"));
  if (c.state_port == 0)
    throw std::invalid_argument("setting 'state_port' 0 (the controller's RTDE port 30010): this bridge reads the "
                                "emulator's JSON-line stream, not AUBO's RTDE; use -1 on a real controller");
  c.watchdog_s = s.get_float("watchdog_s");
  c.request_timeout = s.get_float("request_timeout_s");
  c.connect_timeout = s.get_float("connect_timeout_s");
  c.move_timeout = s.get_float("move_timeout_s");
  c.stop_timeout = s.get_float("stop_timeout_s");
  c.speed_fraction = s.get_float("speed_fraction");
  c.period = s.get_float("control_period");
  c.step_budget = s.get_float("step_budget_s") > 0 ? s.get_float("step_budget_s") : c.period;
  c.max_lead = s.get_float("max_lead_rad");
  c.dry_run = s.get_bool("dry_run");
  c.collisions = s.get_bool("collisions");
  c.urdf = aacher::aubo::urdf_file(s.get_string("urdf"));
  c.max_u = s.get_float("max_u");
  c.max_acceleration = s.get_float("max_acceleration");
  c.controller_watchdog_s = s.get_float("controller_watchdog_s");
  if (c.controller_watchdog_s != 0 && c.controller_watchdog_s < 0.1)
    throw std::invalid_argument("setting 'controller_watchdog_s' " + fmt(c.controller_watchdog_s) +
                                ": the controller's watchdog takes 0.1 s at least (0 turns it off)");
  if (c.controller_watchdog_s != 0 && c.controller_watchdog_s <= c.period)
    throw std::invalid_argument("setting 'controller_watchdog_s' " + fmt(c.controller_watchdog_s) +
                                " must be longer than control_period " + fmt(c.period) +
                                " (it is fed once a step), or 0 (off)");
  c.max_steps = static_cast<uint32_t>(s.get_int("max_steps"));
  c.reward = aacher::aubo_reach::make_reward(s);
  c.start = s.get_string("start");
  read_joint_lists(s, fixed_goal, c);
  check_against_urdf(model, c);
  return c;
}

std::unique_ptr<aacher::aubo::ArmCollisions> collision_model(const Config &c, const aacher::robots::RobotModel &model) {
  if (!c.collisions) {
    P::log(AACHER_LOG_WARN, "aubo_bridge", "collisions: false: goals, starts and set-points are not collision checked");
    return nullptr;
  }
  try {
    return std::make_unique<aacher::aubo::ArmCollisions>(model, std::vector<int>(c.driven.begin(), c.driven.end()));
  } catch (const std::exception &e) {
    throw P::Error(AACHER_IO_ERROR, "setting 'urdf' = '" + c.urdf + "': " + e.what());
  }
}

class BridgeReach : public P::GoalEnv {
 public:
  BridgeReach(const P::Settings &s, bool fixed_goal)
      : fixed_goal_(fixed_goal), model_(load_model(s)), c_(read_config(s, fixed_goal, model_)),
        spaces_(c_.max_u, c_.max_steps), collisions_(collision_model(c_, model_)), goal_(c_.goal) {
    ctl_.set_interrupt(&interrupt_);
    stream_.set_interrupt(&interrupt_);
  }

  ~BridgeReach() override {
    if (may_move_) stop_arm();
    release_arm();
    if (process_claimed_) ProcessClaims::release(c_.key);
  }

  const aacher_env_spec &spec() const override { return spaces_.spec(); }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<P::GoalReward> make_reward() const override {
    return std::make_unique<aacher::sdk::DistanceReward>(c_.reward);
  }

  // The host's stop (SIGINT, SIGTERM), from another thread: every wait of reset and step ends at once, the call
  // stops the arm (the stop keeps its own deadline) and fails, and so does every later call.
  bool interruptible() const override { return true; }
  void interrupt() override { interrupt_.raise(); }

  // Connects (again, after a fault or a link the controller dropped), checks the controller's modes and its
  // acceleration limits, draws the goal and the start, arms the controller's watchdog, moves there and enters
  // servo mode. A controller that is not ready, or a goal or start in collision, makes reset fail with the
  // reason: no episode runs. A failure while the arm may move stops it first.
  void reset(uint64_t seed, float *const *obs) override {
    aacher::aubo_reach::require_buffers(obs, "reset");
    refuse_if_interrupted("reset");
    done_ = true;
    claim_arm();
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    try {
      if (const std::string why = connect_and_check(); !why.empty())
        throw P::Error(AACHER_IO_ERROR, "reset: the controller is not ready for motion: " + why);
      check_acceleration_limits();
      arm_ = ctl_.joints();
      const Joints start = pick_goal_and_start();
      if (!c_.dry_run) arm_watchdog();
      if (!c_.dry_run && c_.start != "current") move_to(start);
      if (!c_.dry_run) {
        may_move_ = true;
        ctl_.set_servo_mode(true);
      }
      arm_ = ctl_.joints();
      feed_watchdog();
    } catch (const RpcError &e) {
      abort_reset(true);
      throw P::Error(AACHER_IO_ERROR, std::string("reset: ") + e.what());
    } catch (...) {
      abort_reset(false);
      throw;
    }
    target_ = previous_target_ = arm_;  // at rest
    last_send_ = Clock::now();
    steps_ = 0;
    done_ = false;
    write(obs);
  }

  // One step. Whatever goes wrong in it (a fault, a refused or late request, an exception of any kind) stops the
  // arm and ends the episode truncated, with the reason as {"reason": "..."} in the step info.
  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    aacher::aubo_reach::require_buffers(obs, "step");
    refuse_if_interrupted("step");
    if (done_) throw std::logic_error("step after the episode ended: call reset first");
    info_.clear();
    bool drop_link = false;  // after an exception of unknown origin the link may be mid-request
    try {
      move_one_step(action);
    } catch (const Interrupted &) {
      done_ = true;
      refuse_if_interrupted("step");
    } catch (const Fault &f) {
      info_ = f.reason;
    } catch (const BudgetError &e) {
      info_ = e.what();
    } catch (const RemoteError &e) {
      info_ = std::string("controller error: ") + e.what();
    } catch (const RpcError &e) {
      info_ = std::string("communication fault: ") + e.what();
    } catch (const std::exception &e) {
      info_ = std::string("unexpected error: ") + e.what();
      drop_link = true;
    } catch (...) {
      info_ = "unexpected error (not a std::exception)";
      drop_link = true;
    }
    ctl_.clear_budget();
    if (!info_.empty()) end_on_fault(drop_link);
    ++steps_;
    write(obs);
    aacher::aubo_reach::score(c_.reward, obs, r);
    r.truncated = (steps_ >= c_.max_steps || !info_.empty()) ? 1 : 0;
    r.info = nullptr;
    if (!info_.empty()) {
      // A reason may quote the controller's bytes: invalid UTF-8 is replaced, never a throw.
      info_json_ = nlohmann::json({{"reason", info_}}).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      r.info = info_json_.c_str();
      P::log(AACHER_LOG_WARN, "aubo_bridge", "episode stopped: " + info_);
    }
    done_ = r.truncated != 0;
    if (done_ && info_.empty()) end_episode();
    if (done_) release_arm();
  }

 private:
  // After the host's interrupt every call fails; the first to see it stops the arm (the links are then mid-request
  // or in a wait: dropped, like after a fault). The destructor still stops an arm this stop did not confirm.
  void refuse_if_interrupted(const char *call) {
    if (!interrupt_.raised()) return;
    if (may_move_) stop_arm();
    ctl_.close();
    stream_.close();
    release_arm();
    throw P::Error(AACHER_IO_ERROR, std::string(call) + ": interrupted: the host asked the env to stop");
  }

  // This process's claim on the arm (ProcessClaims, until the instance is destroyed), then this instance's
  // episode among the instances of this process (ArmClaims, until the episode ends).
  void claim_arm() {
    if (!process_claimed_) {
      ProcessClaims::acquire(c_.key, c_.lock_name);
      process_claimed_ = true;
    }
    if (claimed_) return;
    if (!ArmClaims::claim(c_.key))
      throw P::Error(AACHER_IO_ERROR, "reset: the arm at " + c_.key +
                                          " is in an episode of another instance in this process: run one episode "
                                          "at a time (train.episodes_per_cycle: 1)");
    claimed_ = true;
  }

  void release_arm() {
    if (claimed_) ArmClaims::release(c_.key);
    claimed_ = false;
  }

  // The link (a new one when there is none or it failed), then the modes, then with a state stream its first
  // sample. A link of an earlier episode whose first request fails (the controller dropped it in between) is
  // replaced once: the episode starts rather than failing. Returns not_ready()'s answer.
  std::string connect_and_check() {
    bool fresh = false;
    if (!ctl_.connected() || ctl_.broken()) {
      ctl_.close();
      ctl_.connect(c_.host, c_.port, c_.connect_timeout, c_.request_timeout);
      fresh = true;
    }
    std::string why;
    try {
      why = not_ready();
    } catch (const RemoteError &) {
      throw;
    } catch (const Interrupted &) {
      throw;
    } catch (const RpcError &e) {
      if (fresh) throw;
      P::log(AACHER_LOG_WARN, "aubo_bridge",
             "the link to " + c_.key + " failed since the last episode (" + e.what() + "): connecting again");
      ctl_.close();
      ctl_.connect(c_.host, c_.port, c_.connect_timeout, c_.request_timeout);
      why = not_ready();
    }
    connect_stream();
    return why;
  }

  void connect_stream() {
    if (c_.state_port < 0 || stream_.connected()) return;
    stream_.connect(c_.host, c_.state_port, c_.connect_timeout);
    stream_.pump(std::max(c_.connect_timeout, c_.watchdog_s));
    if (stream_.age_s() > c_.watchdog_s) {
      stream_.close();
      throw RpcError("state stream " + c_.host + ":" + std::to_string(c_.state_port) + ": no sample within " +
                     fmt(std::max(c_.connect_timeout, c_.watchdog_s)) + " s");
    }
  }

  // max_acceleration must not exceed the controller's own limit of any driven joint.
  void check_acceleration_limits() {
    controller_acceleration_ = ctl_.max_accelerations();
    for (int j = 0; j < kDriven; ++j) {
      const int k = c_.driven[j];
      if (c_.max_acceleration > controller_acceleration_[k])
        throw P::Error(AACHER_INVALID_ARGUMENT, "reset: setting 'max_acceleration' " + fmt(c_.max_acceleration) +
                                                    " is above the controller's limit " +
                                                    fmt(controller_acceleration_[k]) + " rad/s^2 of joint " +
                                                    std::to_string(k + 1) + " (RobotConfig.getJointMaxAccelerations)");
    }
  }

  // The controller's watchdog (controller_watchdog_s > 0): armed (action STOP) before anything moves, written once
  // a step; a host that stops stepping, however it stops, has its arm stopped by the controller.
  void arm_watchdog() {
    if (c_.controller_watchdog_s <= 0) return;
    try {
      ctl_.set_watchdog(kWatchdogKey, c_.controller_watchdog_s, kWatchdogStop);
    } catch (const RemoteError &e) {
      throw RemoteError(std::string(e.what()) + " (setting 'controller_watchdog_s': 0 turns the watchdog off)");
    }
    feed_watchdog();
  }

  // last_feed_ is taken before the request: the controller's timeout starts when the write arrives, not earlier,
  // so a step that finds controller_watchdog_s passed since then is sure the watchdog has fired.
  void feed_watchdog() {
    if (c_.dry_run || c_.controller_watchdog_s <= 0) return;
    const auto sent = Clock::now();
    ctl_.feed_watchdog(kWatchdogKey, ++feeds_);
    last_feed_ = sent;
  }

  // A reset that failed: stop the arm if it may move, drop the links after a communication fault, free the arm.
  void abort_reset(bool link_failed) {
    if (may_move_) stop_arm();
    if (link_failed) {
      ctl_.close();
      stream_.close();
    }
    release_arm();
  }

  // A step that faulted: stop the arm (also over a failed link, see Controller::stop), then drop what failed.
  void end_on_fault(bool drop_link) {
    if (!c_.dry_run) stop_arm();
    if (drop_link || ctl_.broken()) ctl_.close();  // reconnected at the next reset
    stream_.close();                                 // reconnected (and waited for) at the next reset
  }

  // The episode reached max_steps: no step is due before the next reset (which comes after the host's updates,
  // for any time), so the arm leaves servo mode and the watchdog is disarmed. If that fails the arm is stopped.
  void end_episode() {
    if (c_.dry_run || !may_move_) return;
    try {
      ctl_.set_servo_mode(false);
      if (c_.controller_watchdog_s > 0) ctl_.set_watchdog(kWatchdogKey, c_.controller_watchdog_s, kWatchdogNone);
      may_move_ = false;
    } catch (const RpcError &e) {
      P::log(AACHER_LOG_WARN, "aubo_bridge",
             std::string("leaving servo mode at the episode's end failed (") + e.what() + "): stopping the arm");
      stop_arm();
      if (ctl_.broken()) ctl_.close();
    }
  }

  // stopJoint, within stop_timeout_s with one reconnect, a refused one sent again; the controller's watchdog and
  // servo timeout stop an arm whose set-points stop arriving, so a stop that is not confirmed is logged, not thrown.
  void stop_arm() {
    if (c_.dry_run) return;
    const std::string why =
        ctl_.stop(c_.stop_timeout, [](const std::string &w) { P::log(AACHER_LOG_WARN, "aubo_bridge", w); });
    if (why.empty())
      may_move_ = false;
    else
      P::log(AACHER_LOG_WARN, "aubo_bridge", "stopJoint not confirmed: " + why);
  }

  // "" when robot mode is Running and safety mode Normal or ReducedMode, else why not.
  std::string not_ready() {
    const aacher::bridge::Modes m = ctl_.modes();
    std::string why;
    if (m.robot != arcs::kRunning)
      why = std::string("robot mode ") + arcs::robot_mode_name(m.robot) + " (" + std::to_string(m.robot) + ")";
    if (m.safety != arcs::kNormal && m.safety != arcs::kReducedMode)
      why += (why.empty() ? "" : ", ") + std::string("safety mode ") + arcs::safety_mode_name(m.safety) + " (" +
             std::to_string(m.safety) + ")";
    return why;
  }

  ArmJoints with_driven(const ArmJoints &base, const Joints &q) const {
    ArmJoints a = base;
    for (int j = 0; j < kDriven; ++j) a[c_.driven[j]] = q[j];
    return a;
  }

  Joints driven_of(const ArmJoints &a) const {
    Joints q{};
    for (int j = 0; j < kDriven; ++j) q[j] = a[c_.driven[j]];
    return q;
  }

  std::string collision(const ArmJoints &q) const { return collisions_ ? collisions_->at(q) : ""; }

  // The first collision on the straight joint-space line from -> to (moveJoint's path), checked every 0.02 rad.
  std::string path_collision(const ArmJoints &from, const ArmJoints &to) const {
    double span = 0;
    for (int k = 0; k < kArm; ++k) span = std::max(span, std::fabs(to[k] - from[k]));
    const int n = std::max(1, static_cast<int>(std::ceil(span / 0.02)));
    for (int i = 1; i <= n; ++i) {
      ArmJoints q{};
      for (int k = 0; k < kArm; ++k) q[k] = from[k] + (to[k] - from[k]) * i / n;
      if (std::string c = collision(q); !c.empty()) return c;
    }
    return "";
  }

  // The episode's goal and start, with the held joints where reset found them. Drawn ones are uniform over the
  // collision-free part of [lower, upper] (a start also needs a free path from the arm); a configured goal or home
  // that collides is refused.
  Joints pick_goal_and_start() {
    if (!fixed_goal_)
      goal_ = aacher::aubo_reach::sample_free(rng_, c_.lo, c_.hi, [this](const Joints &q) {
        return !collision(with_driven(arm_, q)).empty();
      });
    else if (const std::string c = collision(with_driven(arm_, goal_)); !c.empty())
      throw P::Error(AACHER_INVALID_ARGUMENT, "reset: setting 'goal' puts the arm in collision: " + c);
    if (c_.start == "current") return driven_of(arm_);
    if (c_.start == "random")
      return aacher::aubo_reach::sample_free(rng_, c_.lo, c_.hi, [this](const Joints &q) {
        return !path_collision(arm_, with_driven(arm_, q)).empty();
      });
    if (const std::string c = path_collision(arm_, with_driven(arm_, c_.home)); !c.empty() && !c_.dry_run)
      throw P::Error(AACHER_INVALID_ARGUMENT, "reset: the move to 'home' would collide: " + c);
    return c_.home;
  }

  // A planned joint move to the episode's start (outside servo mode), then waits until the arm is there, writing
  // the watchdog's variable meanwhile.
  void move_to(const Joints &start) {
    may_move_ = true;
    ctl_.set_servo_mode(false);
    const ArmJoints goal = with_driven(arm_, start);
    const double speed = 0.5 * c_.speed_fraction * c_.velocity_limit[0];
    if (const int64_t rc = ctl_.move_joint(goal, 1.0, speed); rc != 0)
      throw RpcError("moveJoint to the start returned " + std::to_string(rc) + " (" + arcs::motion_code_name(rc) + ")");
    const auto deadline = Clock::now() + std::chrono::duration<double>(c_.move_timeout);
    for (;;) {
      arm_ = ctl_.joints();
      feed_watchdog();
      double err = 0;
      for (int k = 0; k < kArm; ++k) err = std::max(err, std::fabs(arm_[k] - goal[k]));
      if (err < 0.01) return;
      if (Clock::now() > deadline) throw RpcError("the arm did not reach the start within move_timeout_s");
      interrupt_.sleep_until(Clock::now() + std::chrono::milliseconds(20));
    }
  }

  // The next set-point: the last one moved by 0.05 a, where that move differs from the last period's by at most
  // max_acceleration x period^2 (the set-point's acceleration bound, also as it picks up after the lead bound held
  // it), at most max_lead_rad ahead of the measured joints (a lagging or blocked arm gets a bounded following
  // error), inside [lower, upper]. The last two win over the acceleration bound.
  ArmJoints next_target(const float *action) const {
    const double change = c_.max_acceleration * c_.period * c_.period;
    Joints want{};
    for (int j = 0; j < kDriven; ++j) {
      const int k = c_.driven[j];
      const double a = std::isfinite(action[j]) ? std::clamp<double>(action[j], -c_.max_u, c_.max_u) : 0.0;
      const double last = target_[k] - previous_target_[k];
      const double move = std::clamp(aacher::aubo_reach::kStepScale * a, last - change, last + change);
      const double led = std::clamp(target_[k] + move, arm_[k] - c_.max_lead, arm_[k] + c_.max_lead);
      want[j] = std::clamp(led, c_.lo[j], c_.hi[j]);
    }
    return with_driven(target_, want);
  }

  // The set-point moves linearly over one period: its speed must be allowed (speed_fraction of the URDF's velocity
  // limits), and its change of speed must be within the controller's acceleration limits. Else the step is refused.
  void check_motion(const ArmJoints &next) const {
    for (int k = 0; k < kArm; ++k) {
      const double v = std::fabs(next[k] - target_[k]) / c_.period, vmax = c_.velocity_limit[k] * c_.speed_fraction;
      if (v > vmax)
        throw Fault{"velocity limit: joint " + std::to_string(k + 1) + " would need " + fmt(v) + " rad/s > " +
                    fmt(vmax) + " (speed_fraction " + fmt(c_.speed_fraction) + "); target refused"};
      const double acc = std::fabs(next[k] - 2 * target_[k] + previous_target_[k]) / (c_.period * c_.period);
      if (acc > controller_acceleration_[k])
        throw Fault{"acceleration limit: joint " + std::to_string(k + 1) + " would need " + fmt(acc) +
                    " rad/s^2 > the controller's " + fmt(controller_acceleration_[k]) + "; target refused"};
    }
  }

  // One control period: the watchdog's time, new set-point, checks, servoJoint, the watchdog written, pacing, new
  // state. The controller requests share the period as their time budget. Throws Fault/RpcError.
  void move_one_step(const float *action) {
    if (c_.controller_watchdog_s > 0 && !c_.dry_run) {
      if (const double idle = seconds_since(last_feed_); idle >= c_.controller_watchdog_s)
        throw Fault{"the host did not step for " + fmt(idle) + " s (controller_watchdog_s " +
                    fmt(c_.controller_watchdog_s) + "): the controller's watchdog has stopped the arm"};
    }
    const ArmJoints next = next_target(action);
    check_motion(next);
    if (const std::string c = collision(next); !c.empty()) throw Fault{"collision: " + c + " (set-point refused)"};
    ctl_.set_budget(c_.step_budget, c_.step_budget == c_.period ? "control_period " + fmt(c_.period) + " s"
                                                                 : "step_budget_s " + fmt(c_.step_budget));
    if (const std::string why = not_ready(); !why.empty()) throw Fault{"not ready for motion: " + why};
    check_stream();
    if (!c_.dry_run) {
      servo(next);
      feed_watchdog();
    }
    previous_target_ = target_;
    target_ = next;
    wait_out_period();
    arm_ = ctl_.joints();
  }

  void wait_out_period() {
    const auto due = last_send_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(c_.period));
    if (stream_.connected()) {
      // Wait for the period's end reading the stream (samples are timed as they come), and stop as soon as it has
      // been silent for watchdog_s, not only at the next step.
      for (double left; (left = std::chrono::duration<double>(due - Clock::now()).count()) > 0;) {
        pump_stream(std::min(left, std::max(0.0, c_.watchdog_s - stream_.age_s()) + 1e-3));
        if (const double age = stream_.age_s(); age > c_.watchdog_s) throw stale(age);
      }
    } else {
      interrupt_.sleep_until(due);
    }
    last_send_ = std::max(due, Clock::now());
  }

  void pump_stream(double wait_s) {
    try {
      stream_.pump(wait_s);
    } catch (const Interrupted &) {
      throw;
    } catch (const RpcError &e) {
      throw Fault{std::string("state stream fault: ") + e.what()};
    }
  }

  // The watchdog: no motion unless the state stream delivered a sample within watchdog_s.
  void check_stream() {
    if (c_.state_port < 0) return;
    if (!stream_.connected()) throw Fault{"state stream: not connected"};
    pump_stream(0);
    if (const double age = stream_.age_s(); age > c_.watchdog_s) throw stale(age);
  }

  Fault stale(double age) const {
    return Fault{"state stream stale: no sample for " + fmt(age) + " s (watchdog_s " + fmt(c_.watchdog_s) + ")"};
  }

  // servoJoint with its return codes: queue full / busy are retried once inside the deadline, others end it.
  void servo(const ArmJoints &q) {
    may_move_ = true;
    const auto deadline = Clock::now() + std::chrono::duration<double>(c_.request_timeout);
    for (int attempt = 0;; ++attempt) {
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0) throw Fault{"servoJoint: no accepted answer within request_timeout_s"};
      const int64_t code = ctl_.servo_joint(q, c_.period, left);
      if (code == 0) return;
      if ((code == arcs::kQueueFull || code == arcs::kBusy) && attempt == 0) {
        interrupt_.sleep_until(Clock::now() + std::chrono::milliseconds(2));
        continue;
      }
      throw Fault{"servoJoint returned " + std::to_string(code) + " (" + arcs::motion_code_name(code) + ")"};
    }
  }

  void write(float *const *obs) const { aacher::aubo_reach::write_observation(driven_of(arm_), goal_, obs); }

  bool fixed_goal_;
  const aacher::robots::RobotModel model_;  // the robot description: limits, kinematics of the collision model
  const Config c_;
  aacher::aubo_reach::Spaces spaces_;
  std::unique_ptr<aacher::aubo::ArmCollisions> collisions_;  // null: collisions off
  Joints goal_{};
  bool process_claimed_ = false;  // this instance counts in this process's claim on the arm (until destroyed)
  bool claimed_ = false;          // this instance holds the arm in this process (from reset to the episode's end)
  bool may_move_ = false;         // motion was commanded since the last confirmed stop or end of servo mode
  ArmJoints arm_{}, target_{}, previous_target_{};  // measured joints; the last set-point sent, the one before
  ArmJoints controller_acceleration_{};             // RobotConfig.getJointMaxAccelerations, read in reset
  aacher::aubo_reach::Rng rng_;
  aacher::bridge::Interrupt interrupt_;  // before the links that poll it
  aacher::bridge::Controller ctl_;
  StateStream stream_;
  Clock::time_point last_send_, last_feed_;  // last_feed_: the watchdog's variable last written
  int64_t feeds_ = 0;
  uint32_t steps_ = 0;
  bool done_ = true;
  std::string info_, info_json_;
};

const char *const kStarts[] = {"home", "random", "current"};
const double kLower[kDriven] = {-1.7, -1.7, -1.7, -1.7};
const double kUpper[kDriven] = {1.7, 1.7, 1.7, 1.7};
const double kDrivenJoints[kDriven] = {0, 1, 2, 3};
const double kHome[kDriven] = {0, 0, 0, 0};

#define BRIDGE_COMMON_PARAMS                                                                                        \
  P::param_string("host", "127.0.0.1", nullptr, 0, "controller IPv4 address (numeric)"),                           \
      P::param_int("port", 0, 0, 65535, "JSON-RPC port; 0: $AACHER_AUBO_PORT if set, else 30004"),                  \
      P::param_float("request_timeout_s", 0.2, 1e-3, 10.0, "deadline of every request; a late answer is a fault"), \
      P::param_float("connect_timeout_s", 2.0, 1e-3, 60.0, "deadline of the TCP connect"),                          \
      P::param_float("move_timeout_s", 30.0, 0.1, 600.0, "deadline of the move to the start in reset"),             \
      P::param_float("stop_timeout_s", 0.5, 0.01, 10.0, "deadline of a stop, one reconnect included"),              \
      P::param_float("speed_fraction", 0.8, 0.01, 1.0, "fraction of the joint velocity limits a step may use"),     \
      P::param_float("max_lead_rad", 0.2, 0.01, 3.0, "the set-point stays this close to the measured joints, rad"), \
      P::param_float("max_acceleration", 10.0, 0.1, 100.0,                                                          \
                     "bound of the set-point's acceleration, rad/s^2 (at most the controller's own limits)"),       \
      P::param_float("controller_watchdog_s", 0.5, 0.0, 10.0,                                                       \
                     "the controller's watchdog (stops the arm) when no step comes for this long, s; 0: off"),      \
      P::param_float("control_period", 0.1, 0.004, 1.0, "time per step (servoJoint time), s; simbody_aubo's too"),  \
      P::param_float("step_budget_s", 0.0, 0.0, 10.0,                                                               \
                     "time budget of one step's controller requests, s; 0: control_period"),                        \
      P::param_int("state_port", -1, -1, 65535, "the emulator's state stream port for the watchdog; -1: none"),     \
      P::param_float("watchdog_s", 0.1, 0.005, 10.0, "with a state stream: no motion when its last sample is older"), \
      P::param_bool("collisions", true, "refuse goals, starts and set-points the capsule model finds in collision"), \
      P::param_string("urdf", aacher::aubo::default_urdf(), nullptr, 0,                                               \
                      "AUBO-i5 URDF: the joint limits and the collision model"),                                    \
      P::param_list("lower", kLower, kDriven, -3.1416, 3.1416,                                                      \
                    "lower limits of the driven joints, rad (inside the URDF's)"),                                  \
      P::param_list("upper", kUpper, kDriven, -3.1416, 3.1416,                                                      \
                    "upper limits of the driven joints, rad (inside the URDF's)"),                                  \
      P::param_list("driven_joints", kDrivenJoints, kDriven, 0, 5, "arm joint index (0..5) of each task joint"),   \
      P::param_string("start", "home", kStarts, 3, "episode start: home, random in the limits, or current"),       \
      P::param_list("home", kHome, kDriven, -3.1416, 3.1416, "start of the driven joints when start = home, rad"),  \
      P::param_bool("dry_run", false, "talk to the controller (read state) but send no motion"),                    \
      AUBO_REACH_TASK_PARAMS,                                                                                       \
      P::param_int("max_steps", 50, 1, 100000, "steps per episode (truncated there)")

const aacher_param kReachParams[] = {BRIDGE_COMMON_PARAMS};
const aacher_param kFixedParams[] = {
    BRIDGE_COMMON_PARAMS,
    P::param_list("goal", aacher::aubo_reach::kFixedGoal, kDriven, -3.1416, 3.1416,
                  "the fixed goal, rad (4 joints, in [lower, upper])"),
};

const char *const kDocs[2] = {
    "AuboReach on an AUBO controller over JSON-RPC (real arm or aubo_emulator): random goals",
    "AuboReachFixed on an AUBO controller over JSON-RPC: goal [-0.503, 0.605, -1.676, 1.391]"};

const P::Registry &registry() {
  static const P::Registry r =
      aacher::aubo_reach::registry_of<BridgeReach>(AACHER_FLAG_NONDETERMINISTIC, kDocs, kReachParams, kFixedParams);
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
