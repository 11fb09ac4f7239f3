// Env plugin `aubo_bridge`: AuboReach and AuboReachFixed (the ids of simbody_aubo) on an AUBO controller over its
// JSON-RPC interface (README.md). Every goal, start and set-point is checked before anything is sent.
#include <aacher/plugin.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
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
using aacher::bridge::RemoteError;
using aacher::bridge::RpcError;
using aacher::bridge::StateStream;
using Clock = std::chrono::steady_clock;
namespace arcs = aacher::aubo::arcs;
namespace P = aacher::sdk;

constexpr int kDriven = aacher::aubo_reach::kGoalDim;  // joints the task drives
constexpr int kArm = aacher::aubo::kArmJoints;         // joints of the arm
// AUBO-i5 joint velocity limits, rad/s (URDF), by arm joint.
constexpr ArmJoints kVelocityLimit = {2.5964, 2.5964, 2.5964, 3.1105, 3.1105, 3.1105};

// One arm, one driver: the controllers ("host:port") that an instance of this process is running an episode
// on. The host steps several env instances at once when train.episodes_per_cycle > 1; two of them servoing one
// arm would interleave their set-points, so the second reset is refused instead.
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
  std::string host, key, start, urdf;  // key: "host:port", the arm's name in ArmClaims
  int port = arcs::kRpcPort, state_port = -1;  // state_port -1: no state stream, no watchdog
  double request_timeout = 0.2, connect_timeout = 2, move_timeout = 30, stop_timeout = 0.5, speed_fraction = 0.8,
         period = 0.1, watchdog_s = 0.1, max_lead = 0.2, max_u = 1.7;
  bool dry_run = false, collisions = true;
  uint32_t max_steps = 50;
  aacher::sdk::DistanceReward reward{kDriven, true, 0.1};
  Joints lo{}, hi{}, home{}, goal{};
  std::array<int, kDriven> driven{};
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
    for (int j = 0; j < kDriven; ++j) c.goal[j] = g[j];
  }
}

Config read_config(const P::Settings &s, bool fixed_goal) {
  Config c;
  c.host = s.get_string("host");
  c.port = resolve_port(s.get_int("port"));
  c.key = c.host + ":" + std::to_string(c.port);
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
  c.max_lead = s.get_float("max_lead_rad");
  c.dry_run = s.get_bool("dry_run");
  c.collisions = s.get_bool("collisions");
  c.urdf = aacher::aubo::urdf_file(s.get_string("urdf"));
  c.max_u = s.get_float("max_u");
  c.max_steps = static_cast<uint32_t>(s.get_int("max_steps"));
  c.reward = aacher::aubo_reach::make_reward(s);
  c.start = s.get_string("start");
  read_joint_lists(s, fixed_goal, c);
  return c;
}

std::unique_ptr<aacher::aubo::ArmCollisions> collision_model(const Config &c) {
  if (!c.collisions) {
    P::log(AACHER_LOG_WARN, "aubo_bridge", "collisions: false: goals, starts and set-points are not collision checked");
    return nullptr;
  }
  try {
    return std::make_unique<aacher::aubo::ArmCollisions>(c.urdf, std::vector<int>(c.driven.begin(), c.driven.end()));
  } catch (const std::exception &e) {
    throw P::Error(AACHER_IO_ERROR, "setting 'urdf' = '" + c.urdf + "': " + e.what());
  }
}

class BridgeReach : public P::GoalEnv {
 public:
  BridgeReach(const P::Settings &s, bool fixed_goal)
      : fixed_goal_(fixed_goal), c_(read_config(s, fixed_goal)), spaces_(c_.max_u, c_.max_steps),
        collisions_(collision_model(c_)), goal_(c_.goal) {}

  ~BridgeReach() override {
    if (may_move_) stop_arm();
    release_arm();
  }

  const aacher_env_spec &spec() const override { return spaces_.spec(); }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<P::GoalReward> make_reward() const override {
    return std::make_unique<aacher::sdk::DistanceReward>(c_.reward);
  }

  // Connects (again, after a fault), checks the controller's modes, draws the goal and the start, moves there and
  // enters servo mode. A controller that is not ready, or a goal or start in collision, makes reset fail with the
  // reason: no episode runs. A failure while the arm may move stops it first.
  void reset(uint64_t seed, float *const *obs) override {
    aacher::aubo_reach::require_buffers(obs, "reset");
    done_ = true;
    claim_arm();
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    try {
      connect();
      if (const std::string why = not_ready(); !why.empty())
        throw P::Error(AACHER_IO_ERROR, "reset: the controller is not ready for motion: " + why);
      arm_ = ctl_.joints();
      const Joints start = pick_goal_and_start();
      if (!c_.dry_run && c_.start != "current") move_to(start);
      if (!c_.dry_run) {
        may_move_ = true;
        ctl_.set_servo_mode(true);
      }
      arm_ = ctl_.joints();
    } catch (const RpcError &e) {
      abort_reset(true);
      throw P::Error(AACHER_IO_ERROR, std::string("reset: ") + e.what());
    } catch (...) {
      abort_reset(false);
      throw;
    }
    target_ = arm_;
    last_send_ = Clock::now();
    steps_ = 0;
    done_ = false;
    write(obs);
  }

  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    aacher::aubo_reach::require_buffers(obs, "step");
    if (done_) throw std::logic_error("step after the episode ended: call reset first");
    info_.clear();
    bool link_failed = false;
    try {
      move_one_step(action);
    } catch (const Fault &f) {
      info_ = f.reason;
    } catch (const RemoteError &e) {
      info_ = std::string("controller error: ") + e.what();
    } catch (const RpcError &e) {
      info_ = std::string("communication fault: ") + e.what();
      link_failed = true;
    }
    if (!info_.empty()) end_on_fault(link_failed);
    ++steps_;
    write(obs);
    aacher::aubo_reach::score(c_.reward, obs, r);
    r.truncated = (steps_ >= c_.max_steps || !info_.empty()) ? 1 : 0;
    r.info = nullptr;
    if (!info_.empty()) {
      info_json_ = nlohmann::json({{"reason", info_}}).dump();
      r.info = info_json_.c_str();
      P::log(AACHER_LOG_WARN, "aubo_bridge", "episode stopped: " + info_);
    }
    done_ = r.truncated != 0;
    if (done_) release_arm();
  }

 private:
  void claim_arm() {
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

  // The links, and with a state stream its first sample before any motion.
  void connect() {
    if (!ctl_.connected()) ctl_.connect(c_.host, c_.port, c_.connect_timeout, c_.request_timeout);
    if (c_.state_port < 0 || stream_.connected()) return;
    stream_.connect(c_.host, c_.state_port, c_.connect_timeout);
    stream_.pump(std::max(c_.connect_timeout, c_.watchdog_s));
    if (stream_.age_s() > c_.watchdog_s) {
      stream_.close();
      throw RpcError("state stream " + c_.host + ":" + std::to_string(c_.state_port) + ": no sample within " +
                     fmt(std::max(c_.connect_timeout, c_.watchdog_s)) + " s");
    }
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
  void end_on_fault(bool link_failed) {
    if (!c_.dry_run) stop_arm();
    if (link_failed) ctl_.close();  // reconnected at the next reset
    stream_.close();                // reconnected (and waited for) at the next reset
  }

  // stopJoint, within stop_timeout_s with one reconnect; the controller's own watchdog stops an arm whose
  // set-points stop arriving, so a stop that is not confirmed is logged, not thrown.
  void stop_arm() {
    if (c_.dry_run) return;
    const std::string why = ctl_.stop(c_.stop_timeout);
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

  // A planned joint move to the episode's start (outside servo mode), then waits until the arm is there.
  void move_to(const Joints &start) {
    may_move_ = true;
    ctl_.set_servo_mode(false);
    const ArmJoints goal = with_driven(arm_, start);
    const double speed = 0.5 * c_.speed_fraction * kVelocityLimit[0];
    if (const int64_t rc = ctl_.move_joint(goal, 1.0, speed); rc != 0)
      throw RpcError("moveJoint to the start returned " + std::to_string(rc) + " (" + arcs::motion_code_name(rc) + ")");
    const auto deadline = Clock::now() + std::chrono::duration<double>(c_.move_timeout);
    for (;;) {
      arm_ = ctl_.joints();
      double err = 0;
      for (int k = 0; k < kArm; ++k) err = std::max(err, std::fabs(arm_[k] - goal[k]));
      if (err < 0.01) return;
      if (Clock::now() > deadline) throw RpcError("the arm did not reach the start within move_timeout_s");
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  // The next set-point: the last one moved by 0.05 a, at most max_lead_rad ahead of the measured joints (a
  // lagging or blocked arm gets a bounded following error), inside [lower, upper] (the limits win).
  ArmJoints next_target(const float *action) const {
    Joints want{};
    for (int j = 0; j < kDriven; ++j) {
      const int k = c_.driven[j];
      const double a = std::isfinite(action[j]) ? std::clamp<double>(action[j], -c_.max_u, c_.max_u) : 0.0;
      const double led = std::clamp(target_[k] + aacher::aubo_reach::kStepScale * a, arm_[k] - c_.max_lead,
                                    arm_[k] + c_.max_lead);
      want[j] = std::clamp(led, c_.lo[j], c_.hi[j]);
    }
    return with_driven(target_, want);
  }

  // One control period: new set-point, checks, servoJoint, pacing, new state. Throws Fault/RpcError.
  void move_one_step(const float *action) {
    const ArmJoints next = next_target(action);
    for (int k = 0; k < kArm; ++k) {  // the set-point moves linearly over one period: its speed must be allowed
      const double v = std::fabs(next[k] - target_[k]) / c_.period, vmax = kVelocityLimit[k] * c_.speed_fraction;
      if (v > vmax)
        throw Fault{"velocity limit: joint " + std::to_string(k + 1) + " would need " + fmt(v) + " rad/s > " +
                    fmt(vmax) + " (speed_fraction " + fmt(c_.speed_fraction) + "); target refused"};
    }
    if (const std::string c = collision(next); !c.empty()) throw Fault{"collision: " + c + " (set-point refused)"};
    if (const std::string why = not_ready(); !why.empty()) throw Fault{"not ready for motion: " + why};
    check_stream();
    if (!c_.dry_run) servo(next);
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
      std::this_thread::sleep_until(due);
    }
    last_send_ = std::max(due, Clock::now());
  }

  void pump_stream(double wait_s) {
    try {
      stream_.pump(wait_s);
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
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      throw Fault{"servoJoint returned " + std::to_string(code) + " (" + arcs::motion_code_name(code) + ")"};
    }
  }

  void write(float *const *obs) const { aacher::aubo_reach::write_observation(driven_of(arm_), goal_, obs); }

  bool fixed_goal_;
  const Config c_;
  aacher::aubo_reach::Spaces spaces_;
  std::unique_ptr<aacher::aubo::ArmCollisions> collisions_;  // null: collisions off
  Joints goal_{};
  bool claimed_ = false;   // this instance holds the arm (from reset to the end of the episode)
  bool may_move_ = false;  // motion was commanded since the last confirmed stop
  ArmJoints arm_{}, target_{};  // measured joints; the last set-point sent
  aacher::aubo_reach::Rng rng_;
  aacher::bridge::Controller ctl_;
  StateStream stream_;
  Clock::time_point last_send_;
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
      P::param_float("control_period", 0.1, 0.004, 1.0, "time per step (servoJoint time), s; simbody_aubo's too"),  \
      P::param_int("state_port", -1, -1, 65535, "the emulator's state stream port for the watchdog; -1: none"),     \
      P::param_float("watchdog_s", 0.1, 0.005, 10.0, "with a state stream: no motion when its last sample is older"), \
      P::param_bool("collisions", true, "refuse goals, starts and set-points the capsule model finds in collision"), \
      P::param_string("urdf", aacher::aubo::default_urdf(), nullptr, 0, "AUBO-i5 URDF for the collision model"),             \
      P::param_list("lower", kLower, kDriven, -3.05, 3.05, "lower joint limits of the driven joints, rad"),         \
      P::param_list("upper", kUpper, kDriven, -3.05, 3.05, "upper joint limits of the driven joints, rad"),         \
      P::param_list("driven_joints", kDrivenJoints, kDriven, 0, 5, "arm joint index (0..5) of each task joint"),   \
      P::param_string("start", "home", kStarts, 3, "episode start: home, random in the limits, or current"),       \
      P::param_list("home", kHome, kDriven, -3.05, 3.05, "start of the driven joints when start = home, rad"),      \
      P::param_bool("dry_run", false, "talk to the controller (read state) but send no motion"),                    \
      AUBO_REACH_TASK_PARAMS,                                                                                       \
      P::param_int("max_steps", 50, 1, 100000, "steps per episode (truncated there)")

const aacher_param kReachParams[] = {BRIDGE_COMMON_PARAMS};
const aacher_param kFixedParams[] = {
    BRIDGE_COMMON_PARAMS,
    P::param_list("goal", aacher::aubo_reach::kFixedGoal, kDriven, -3.05, 3.05, "the fixed goal, rad (4 joints)"),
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
