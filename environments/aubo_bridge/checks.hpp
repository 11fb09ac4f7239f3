// The checks before motion (README.md, "What is checked before motion") that need no controller: collisions of
// goals, starts, paths and set-points on the capsule model, the next set-point under the lead, acceleration and
// joint limits, its speed and acceleration, and the controller's modes and acceleration limits as read.
#pragma once

#include <memory>
#include <string>

#include "controller.hpp"
#include "settings.hpp"

namespace aacher::bridge {

// A fault that ends the episode: the reason goes to info.
struct Fault {
  std::string reason;
};

// "" when robot mode is Running and safety mode Normal or ReducedMode, else why not (the modes' names).
std::string not_ready(const Modes &m);

class MotionChecks {
 public:
  // The collision model of `model` unless the settings turn it off (logged as a warning).
  MotionChecks(const Config &c, const robots::RobotModel &model);

  // The arm's 6 joints: `base` with the driven ones from q; and the driven joints of a.
  ArmJoints with_driven(const ArmJoints &base, const Joints &q) const;
  Joints driven_of(const ArmJoints &a) const;

  // The links in collision at q ("" when free or collisions are off).
  std::string collision(const ArmJoints &q) const;
  // The first collision on the straight joint-space line from -> to (moveJoint's path), checked every 0.02 rad.
  std::string path_collision(const ArmJoints &from, const ArmJoints &to) const;

  // The next set-point after `target` (and `previous`, the one before) for `action`, with the arm at `arm`.
  ArmJoints next_target(const float *action, const ArmJoints &target, const ArmJoints &previous,
                        const ArmJoints &arm) const;
  // Throws Fault when moving the set-point from `target` to `next` in one period is too fast for the settings or
  // accelerates more than the controller's limits.
  void check_motion(const ArmJoints &next, const ArmJoints &target, const ArmJoints &previous,
                    const ArmJoints &controller_acceleration) const;
  // Throws sdk::Error when max_acceleration is above the controller's limit of a driven joint.
  void check_acceleration_limits(const ArmJoints &controller_acceleration) const;

 private:
  const Config &c_;
  std::unique_ptr<aubo::ArmCollisions> collisions_;  // null: collisions off
};

}  // namespace aacher::bridge
