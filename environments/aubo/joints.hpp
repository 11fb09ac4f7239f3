// The AUBO-i5's joints: the six of the arm, in the controller's order, and the four the AuboReach task drives.
// C++17, so aubo_sim.cpp (C++17 for Simbody) can include it.
#pragma once

#include <array>

namespace aacher::aubo {

// The six joints of the arm, in the controller's order (arm joint index 0..5).
inline constexpr int kArmJoints = 6;
inline const char *const kArmJointNames[kArmJoints] = {"shoulder_joint", "upperArm_joint", "foreArm_joint",
                                                       "wrist1_joint",   "wrist2_joint",   "wrist3_joint"};
using ArmJoints = std::array<double, kArmJoints>;

// The four driven joints of the task, in this order; wrist2_joint and wrist3_joint are held at 0 (the Simbody arm
// welds them; the bridge maps the four to arm joints by its setting driven_joints, default 0..3).
inline constexpr int kDriven = 4;
using Joints = std::array<double, kDriven>;
inline const char *const kDrivenJoints[kDriven] = {"shoulder_joint", "upperArm_joint", "foreArm_joint",
                                                   "wrist1_joint"};

}  // namespace aacher::aubo
