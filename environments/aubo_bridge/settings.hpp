// The bridge's settings (README.md, "Pointing it at a real controller"): the schema of both ids and the checked
// Config read from it. A bad setting is an std::invalid_argument (a bad file an sdk::Error) naming it.
#pragma once

#include <aacher/plugin.hpp>

#include <array>
#include <cstdint>
#include <string>

#include "arcs.hpp"
#include "aubo_reach.hpp"
#include "capsules.hpp"

namespace aacher::bridge {

using aubo::ArmJoints;
using aubo::Joints;
using aubo::kArmJoints;
using aubo::kDriven;

// The settings, checked: a bad one is an std::invalid_argument naming it.
struct Config {
  std::string host, key, lock_name, start, urdf;  // key: "host:port", the arm's name in the claims
  int port = aubo::arcs::kRpcPort, state_port = -1;  // state_port -1: no state stream, no watchdog
  double request_timeout = 0.2, connect_timeout = 2, move_timeout = 30, stop_timeout = 0.5, speed_fraction = 0.8,
         period = 0.1, step_budget = 0.1, watchdog_s = 0.1, max_lead = 0.2, max_u = 1.7, max_acceleration = 10,
         controller_watchdog_s = 0.5;  // 0: off
  bool dry_run = false, collisions = true;
  uint32_t max_steps = 50;
  sdk::DistanceReward reward{kDriven, true, 0.1};
  Joints lo{}, hi{}, home{}, goal{};
  std::array<int, kDriven> driven{};
  ArmJoints velocity_limit{};  // rad/s, by arm joint, from the robot description
};

// v with 4 significant digits, for messages.
std::string fmt(double v);

// The robot description the limits (and the collision model) come from: setting 'urdf'.
robots::RobotModel load_model(const sdk::Settings &s);

// The settings of an instance (fixed_goal: AuboReachFixed, which has 'goal'), checked, the limits against `model`.
Config read_config(const sdk::Settings &s, bool fixed_goal, const robots::RobotModel &model);

// The schema: every setting of AuboReach; AuboReachFixed adds 'goal'.
inline const char *const kStarts[] = {"home", "random", "current"};
inline const double kDrivenJoints[kDriven] = {0, 1, 2, 3};
inline const double kHome[kDriven] = {0, 0, 0, 0};

#define BRIDGE_COMMON_PARAMS                                                                                           \
  sdk::param_string("host", "127.0.0.1", nullptr, 0, "controller IPv4 address (numeric)"),                             \
      sdk::param_int("port", 0, 0, 65535, "JSON-RPC port; 0: $AACHER_AUBO_PORT if set, else 30004"),                   \
      sdk::param_float("request_timeout_s", 0.2, 1e-3, 10.0, "deadline of every request; a late answer is a fault"),   \
      sdk::param_float("connect_timeout_s", 2.0, 1e-3, 60.0, "deadline of the TCP connect"),                           \
      sdk::param_float("move_timeout_s", 30.0, 0.1, 600.0, "deadline of the move to the start in reset"),              \
      sdk::param_float("stop_timeout_s", 0.5, 0.01, 10.0, "deadline of a stop, one reconnect included"),               \
      sdk::param_float("speed_fraction", 0.8, 0.01, 1.0, "fraction of the joint velocity limits a step may use"),      \
      sdk::param_float("max_lead_rad", 0.2, 0.01, 3.0, "the set-point stays this close to the measured joints, rad"),  \
      sdk::param_float("max_acceleration", 10.0, 0.1, 100.0,                                                           \
                       "bound of the set-point's acceleration, rad/s^2 (at most the controller's own limits)"),        \
      sdk::param_float("controller_watchdog_s", 0.5, 0.0, 10.0,                                                        \
                       "the controller's watchdog (stops the arm) when no step comes for this long, s; 0: off"),       \
      sdk::param_float("control_period", 0.1, 0.004, 1.0, "time per step (servoJoint time), s; simbody_aubo's too"),   \
      sdk::param_float("step_budget_s", 0.0, 0.0, 10.0,                                                                \
                       "time budget of one step's controller requests, s; 0: control_period"),                         \
      sdk::param_int("state_port", -1, -1, 65535, "the emulator's state stream port for the watchdog; -1: none"),      \
      sdk::param_float("watchdog_s", 0.1, 0.005, 10.0,                                                                 \
                       "with a state stream: no motion when its last sample is older"),                                \
      sdk::param_bool("collisions", true, "refuse goals, starts and set-points the capsule model finds in collision"), \
      sdk::param_string("urdf", aacher::aubo::default_urdf(), nullptr, 0,                                              \
                        "AUBO-i5 URDF: the joint limits and the collision model"),                                     \
      sdk::param_list("lower", aubo_reach::kLower, kDriven, -3.1416, 3.1416,                                                       \
                      "lower limits of the driven joints, rad (inside the URDF's)"),                                   \
      sdk::param_list("upper", aubo_reach::kUpper, kDriven, -3.1416, 3.1416,                                                       \
                      "upper limits of the driven joints, rad (inside the URDF's)"),                                   \
      sdk::param_list("driven_joints", kDrivenJoints, kDriven, 0, 5, "arm joint index (0..5) of each task joint"),     \
      sdk::param_string("start", "home", kStarts, 3, "episode start: home, random in the limits, or current"),         \
      sdk::param_list("home", kHome, kDriven, -3.1416, 3.1416, "start of the driven joints when start = home, rad"),   \
      sdk::param_bool("dry_run", false, "talk to the controller (read state) but send no motion"),                     \
      AUBO_REACH_TASK_PARAMS,                                                                                          \
      sdk::param_int("max_steps", 50, 1, 100000, "steps per episode (truncated there)")

inline const aacher_param kReachParams[] = {BRIDGE_COMMON_PARAMS};
inline const aacher_param kFixedParams[] = {
    BRIDGE_COMMON_PARAMS,
    sdk::param_list("goal", aacher::aubo_reach::kFixedGoal, kDriven, -3.1416, 3.1416,
                    "the fixed goal, rad (4 joints, in [lower, upper])"),
};

#undef BRIDGE_COMMON_PARAMS

}  // namespace aacher::bridge
