#include "settings.hpp"

#include <arpa/inet.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <utility>
#include <vector>

namespace aacher::bridge {

namespace arcs = aubo::arcs;

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

namespace {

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

// The robot description's joint of arm joint k (its name in aubo::kArmJointNames), with position and velocity
// limits, else std::invalid_argument naming the file.
const robots::Joint &urdf_joint(const robots::RobotModel &model, int k) {
  const int i = model.joint_index(aubo::kArmJointNames[k]);
  if (i < 0) throw std::invalid_argument(model.source_file + ": no joint '" + aubo::kArmJointNames[k] + "'");
  const robots::Joint &joint = model.joints[i];
  if (!joint.has_limits || !(joint.velocity > 0))
    throw std::invalid_argument(model.source_file + ": joint '" + joint.name + "' has no position or velocity limit");
  return joint;
}

// lower/upper inside the robot description's limits of each driven joint; the velocity limits from it too.
void check_against_urdf(const robots::RobotModel &model, Config &c) {
  for (int k = 0; k < kArmJoints; ++k) c.velocity_limit[k] = urdf_joint(model, k).velocity;
  for (int j = 0; j < kDriven; ++j) {
    const robots::Joint &joint = urdf_joint(model, c.driven[j]);
    for (const auto &[key, v] : {std::pair<const char *, double>{"lower", c.lo[j]}, {"upper", c.hi[j]}})
      if (v < joint.lower || v > joint.upper)
        throw std::invalid_argument(std::string("setting '") + key + "': " + fmt(v) + " for joint " +
                                    std::to_string(j) + " (" + joint.name + ") is outside its URDF limits [" +
                                    fmt(joint.lower) + ", " + fmt(joint.upper) + "] (" + model.source_file + ")");
  }
}

void read_joint_lists(const sdk::Settings &s, bool fixed_goal, Config &c) {
  using aubo_reach::joints_setting;
  const Joints lo = joints_setting(s, "lower"), hi = joints_setting(s, "upper");
  const Joints dj = joints_setting(s, "driven_joints"), home = joints_setting(s, "home");
  for (int j = 0; j < kDriven; ++j) {
    c.lo[j] = lo[j];
    c.hi[j] = hi[j];
    if (!(c.lo[j] < c.hi[j]))
      throw std::invalid_argument("settings 'lower'/'upper': joint " + std::to_string(j) + " has lower " +
                                  fmt(c.lo[j]) + " >= upper " + fmt(c.hi[j]));
    if (dj[j] != std::floor(dj[j]) || dj[j] < 0 || dj[j] >= kArmJoints)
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
    const Joints g = aubo_reach::joints_setting(s, "goal");
    for (int j = 0; j < kDriven; ++j) {
      c.goal[j] = g[j];
      if (c.goal[j] < c.lo[j] || c.goal[j] > c.hi[j])
        throw std::invalid_argument("setting 'goal': " + fmt(c.goal[j]) + " is outside [lower, upper] of joint " +
                                    std::to_string(j) + ": a goal the set-points cannot reach");
    }
  }
}

}  // namespace

robots::RobotModel load_model(const sdk::Settings &s) {
  const std::string urdf = s.get_string("urdf");
  try {
    return robots::load_urdf(urdf);
  } catch (const std::exception &e) {
    throw sdk::Error(AACHER_IO_ERROR, "setting 'urdf' = '" + urdf + "': " + e.what());
  }
}

Config read_config(const sdk::Settings &s, bool fixed_goal, const robots::RobotModel &model) {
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
  c.urdf = aubo::urdf_file(s.get_string("urdf"));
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
  c.reward = aubo_reach::make_reward(s);
  c.start = s.get_string("start");
  read_joint_lists(s, fixed_goal, c);
  check_against_urdf(model, c);
  return c;
}

}  // namespace aacher::bridge
