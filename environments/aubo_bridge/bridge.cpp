// Env plugin `aubo_bridge`: AuboReach and AuboReachFixed (the ids of simbody_aubo) on an AUBO controller over its
// JSON-RPC interface (README.md). Every goal, start and set-point is checked before anything is sent.
#include <aacher/plugin.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "checks.hpp"
#include "claims.hpp"
#include "controller.hpp"
#include "rpc.hpp"
#include "settings.hpp"
#include "watchdogs.hpp"

namespace {

using aacher::aubo::ArmJoints;
using aacher::aubo::Joints;
using aacher::aubo::kArmJoints;
using aacher::aubo::kDriven;
using aacher::bridge::ArmClaims;
using aacher::bridge::BudgetError;
using aacher::bridge::Config;
using aacher::bridge::Fault;
using aacher::bridge::fmt;
using aacher::bridge::Interrupted;
using aacher::bridge::ProcessClaims;
using aacher::bridge::RemoteError;
using aacher::bridge::RpcError;
using aacher::bridge::StateStream;
using Clock = std::chrono::steady_clock;
namespace arcs = aacher::aubo::arcs;
namespace P = aacher::sdk;

class BridgeReach : public P::GoalEnv {
 public:
  BridgeReach(const P::Settings &s, bool fixed_goal)
      : fixed_goal_(fixed_goal), model_(aacher::bridge::load_model(s)),
        c_(aacher::bridge::read_config(s, fixed_goal, model_)), spaces_(c_.max_u, c_.max_steps),
        checks_(c_, model_), goal_(c_.goal), watch_(c_, ctl_, stream_, interrupt_) {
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
      controller_acceleration_ = ctl_.max_accelerations();
      checks_.check_acceleration_limits(controller_acceleration_);
      arm_ = ctl_.joints();
      const Joints start = pick_goal_and_start();
      watch_.arm();
      if (!c_.dry_run && c_.start != "current") move_to(start);
      if (!c_.dry_run) {
        may_move_ = true;
        ctl_.set_servo_mode(true);
      }
      arm_ = ctl_.joints();
      watch_.feed();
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
  // ---- Reset: the claims on the arm, the link, the goal and the start, the move.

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
    watch_.connect_stream();
    return why;
  }

  // The controller's modes, as checks.hpp's not_ready() reads them.
  std::string not_ready() { return aacher::bridge::not_ready(ctl_.modes()); }

  // The episode's goal and start, with the held joints where reset found them. Drawn ones are uniform over the
  // collision-free part of [lower, upper] (a start also needs a free path from the arm); a configured goal or home
  // that collides is refused.
  Joints pick_goal_and_start() {
    if (!fixed_goal_)
      goal_ = aacher::aubo_reach::sample_free(rng_, c_.lo, c_.hi, [this](const Joints &q) {
        return !checks_.collision(checks_.with_driven(arm_, q)).empty();
      });
    else if (const std::string c = checks_.collision(checks_.with_driven(arm_, goal_)); !c.empty())
      throw P::Error(AACHER_INVALID_ARGUMENT, "reset: setting 'goal' puts the arm in collision: " + c);
    if (c_.start == "current") return checks_.driven_of(arm_);
    if (c_.start == "random")
      return aacher::aubo_reach::sample_free(rng_, c_.lo, c_.hi, [this](const Joints &q) {
        return !checks_.path_collision(arm_, checks_.with_driven(arm_, q)).empty();
      });
    const std::string c = checks_.path_collision(arm_, checks_.with_driven(arm_, c_.home));
    if (!c.empty() && !c_.dry_run)
      throw P::Error(AACHER_INVALID_ARGUMENT, "reset: the move to 'home' would collide: " + c);
    return c_.home;
  }

  // A planned joint move to the episode's start (outside servo mode), then waits until the arm is there, writing
  // the watchdog's variable meanwhile.
  void move_to(const Joints &start) {
    may_move_ = true;
    ctl_.set_servo_mode(false);
    const ArmJoints goal = checks_.with_driven(arm_, start);
    const double speed = 0.5 * c_.speed_fraction * c_.velocity_limit[0];
    if (const int64_t rc = ctl_.move_joint(goal, 1.0, speed); rc != 0)
      throw RpcError("moveJoint to the start returned " + std::to_string(rc) + " (" + arcs::motion_code_name(rc) + ")");
    const auto deadline = Clock::now() + std::chrono::duration<double>(c_.move_timeout);
    for (;;) {
      arm_ = ctl_.joints();
      watch_.feed();
      double err = 0;
      for (int k = 0; k < kArmJoints; ++k) err = std::max(err, std::fabs(arm_[k] - goal[k]));
      if (err < 0.01) return;
      if (Clock::now() > deadline) throw RpcError("the arm did not reach the start within move_timeout_s");
      interrupt_.sleep_until(Clock::now() + std::chrono::milliseconds(20));
    }
  }

  // ---- One control period: the set-point, its checks, servoJoint, the pacing and the state stream.

  // One control period: the watchdogs, new set-point, checks, servoJoint, the controller's watchdog fed, pacing,
  // new state. The controller requests share the period as their time budget. Throws Fault/RpcError.
  void move_one_step(const float *action) {
    watch_.check_host_idle();
    const ArmJoints next = checks_.next_target(action, target_, previous_target_, arm_);
    checks_.check_motion(next, target_, previous_target_, controller_acceleration_);
    if (const std::string c = checks_.collision(next); !c.empty())
      throw Fault{"collision: " + c + " (set-point refused)"};
    ctl_.set_budget(c_.step_budget, c_.step_budget == c_.period ? "control_period " + fmt(c_.period) + " s"
                                                                 : "step_budget_s " + fmt(c_.step_budget));
    if (const std::string why = not_ready(); !why.empty()) throw Fault{"not ready for motion: " + why};
    watch_.check_stream();
    if (!c_.dry_run) {
      servo(next);
      watch_.feed();
    }
    previous_target_ = target_;
    target_ = next;
    wait_out_period();
    arm_ = ctl_.joints();
  }

  void wait_out_period() {
    const auto due = last_send_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(c_.period));
    watch_.wait_until(due);
    last_send_ = std::max(due, Clock::now());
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

  void write(float *const *obs) const { aacher::aubo_reach::write_observation(checks_.driven_of(arm_), goal_, obs); }

  // ---- The stop, and the episode's end.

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
      watch_.disarm();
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

  bool fixed_goal_;
  const aacher::robots::RobotModel model_;  // the robot description: limits, kinematics of the collision model
  const Config c_;
  aacher::aubo_reach::Spaces spaces_;
  const aacher::bridge::MotionChecks checks_;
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
  aacher::bridge::Watchdogs watch_;
  Clock::time_point last_send_;
  uint32_t steps_ = 0;
  bool done_ = true;
  std::string info_, info_json_;
};

const char *const kDocs[2] = {
    "AuboReach on an AUBO controller over JSON-RPC (real arm or aubo_emulator): random goals",
    "AuboReachFixed on an AUBO controller over JSON-RPC: goal [-0.503, 0.605, -1.676, 1.391]"};

const P::Registry &registry() {
  static const P::Registry r =
      aacher::aubo_reach::registry_of<BridgeReach>(AACHER_FLAG_NONDETERMINISTIC, kDocs, aacher::bridge::kReachParams,
                                                   aacher::bridge::kFixedParams);
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
