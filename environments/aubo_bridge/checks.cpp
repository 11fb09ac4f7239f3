#include "checks.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace aacher::bridge {
namespace arcs = aubo::arcs;
namespace {

std::unique_ptr<aubo::ArmCollisions> collision_model(const Config &c, const robots::RobotModel &model) {
  if (!c.collisions) {
    sdk::log(AACHER_LOG_WARN, "aubo_bridge",
             "collisions: false: goals, starts and set-points are not collision checked");
    return nullptr;
  }
  try {
    return std::make_unique<aubo::ArmCollisions>(model, std::vector<int>(c.driven.begin(), c.driven.end()));
  } catch (const std::exception &e) {
    throw sdk::Error(AACHER_IO_ERROR, "setting 'urdf' = '" + c.urdf + "': " + e.what());
  }
}

}  // namespace

std::string not_ready(const Modes &m) {
  std::string why;
  if (m.robot != arcs::kRunning)
    why = std::string("robot mode ") + arcs::robot_mode_name(m.robot) + " (" + std::to_string(m.robot) + ")";
  if (m.safety != arcs::kNormal && m.safety != arcs::kReducedMode)
    why += (why.empty() ? "" : ", ") + std::string("safety mode ") + arcs::safety_mode_name(m.safety) + " (" +
           std::to_string(m.safety) + ")";
  return why;
}

MotionChecks::MotionChecks(const Config &c, const robots::RobotModel &model)
    : c_(c), collisions_(collision_model(c, model)) {}

ArmJoints MotionChecks::with_driven(const ArmJoints &base, const Joints &q) const {
  ArmJoints a = base;
  for (int j = 0; j < kDriven; ++j) a[c_.driven[j]] = q[j];
  return a;
}

Joints MotionChecks::driven_of(const ArmJoints &a) const {
  Joints q{};
  for (int j = 0; j < kDriven; ++j) q[j] = a[c_.driven[j]];
  return q;
}

std::string MotionChecks::collision(const ArmJoints &q) const { return collisions_ ? collisions_->at(q) : ""; }

std::string MotionChecks::path_collision(const ArmJoints &from, const ArmJoints &to) const {
  double span = 0;
  for (int k = 0; k < kArmJoints; ++k) span = std::max(span, std::fabs(to[k] - from[k]));
  const int n = std::max(1, static_cast<int>(std::ceil(span / 0.02)));
  for (int i = 1; i <= n; ++i) {
    ArmJoints q{};
    for (int k = 0; k < kArmJoints; ++k) q[k] = from[k] + (to[k] - from[k]) * i / n;
    if (std::string c = collision(q); !c.empty()) return c;
  }
  return "";
}

// The last set-point moved by 0.05 a, where that move differs from the last period's by at most max_acceleration x
// period^2 (the set-point's acceleration bound, also as it picks up after the lead bound held it), at most
// max_lead_rad ahead of the measured joints (a lagging or blocked arm gets a bounded following error), inside
// [lower, upper]. The last two win over the acceleration bound.
ArmJoints MotionChecks::next_target(const float *action, const ArmJoints &target, const ArmJoints &previous,
                                    const ArmJoints &arm) const {
  const double change = c_.max_acceleration * c_.period * c_.period;
  Joints want{};
  for (int j = 0; j < kDriven; ++j) {
    const int k = c_.driven[j];
    const double last = target[k] - previous[k];
    const double move = std::clamp(aubo_reach::target_change(action[j], c_.max_u), last - change, last + change);
    const double led = std::clamp(target[k] + move, arm[k] - c_.max_lead, arm[k] + c_.max_lead);
    want[j] = std::clamp(led, c_.lo[j], c_.hi[j]);
  }
  return with_driven(target, want);
}

// The set-point moves linearly over one period: its speed must be allowed (speed_fraction of the URDF's velocity
// limits), and its change of speed must be within the controller's acceleration limits.
void MotionChecks::check_motion(const ArmJoints &next, const ArmJoints &target, const ArmJoints &previous,
                                const ArmJoints &controller_acceleration) const {
  for (int k = 0; k < kArmJoints; ++k) {
    const double v = std::fabs(next[k] - target[k]) / c_.period, vmax = c_.velocity_limit[k] * c_.speed_fraction;
    if (v > vmax)
      throw Fault{"velocity limit: joint " + std::to_string(k + 1) + " would need " + fmt(v) + " rad/s > " +
                  fmt(vmax) + " (speed_fraction " + fmt(c_.speed_fraction) + "); target refused"};
    const double acc = std::fabs(next[k] - 2 * target[k] + previous[k]) / (c_.period * c_.period);
    if (acc > controller_acceleration[k])
      throw Fault{"acceleration limit: joint " + std::to_string(k + 1) + " would need " + fmt(acc) +
                  " rad/s^2 > the controller's " + fmt(controller_acceleration[k]) + "; target refused"};
  }
}

void MotionChecks::check_acceleration_limits(const ArmJoints &controller_acceleration) const {
  for (int j = 0; j < kDriven; ++j) {
    const int k = c_.driven[j];
    if (c_.max_acceleration > controller_acceleration[k])
      throw sdk::Error(AACHER_INVALID_ARGUMENT, "reset: setting 'max_acceleration' " + fmt(c_.max_acceleration) +
                                                    " is above the controller's limit " +
                                                    fmt(controller_acceleration[k]) + " rad/s^2 of joint " +
                                                    std::to_string(k + 1) + " (RobotConfig.getJointMaxAccelerations)");
  }
}

}  // namespace aacher::bridge
