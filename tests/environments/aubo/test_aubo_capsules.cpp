// The physics-free capsule model (capsules.hpp), which the bridge checks goals, starts and set-points with, is the
// Simbody env's: the same capsules, pairs and verdicts, with the kinematics of the robot model instead of Simbody.
#include <gtest/gtest.h>

#include <random>

#include "aubo_sim.hpp"
#include "capsules.hpp"

namespace {

using aacher::aubo::ArmCollisions;
using aacher::aubo::AuboSim;

TEST(Capsules, TheArmModelIsTheSimbodyModel) {
  aacher::aubo::SimOptions o;
  o.urdf = aacher::aubo::default_urdf();
  const AuboSim sim(o);
  const ArmCollisions arm(aacher::aubo::default_urdf(), {0, 1, 2, 3});
  EXPECT_EQ(arm.capsules().capsules().size(), sim.capsules().size());
  EXPECT_EQ(arm.capsules().checked_pairs(), sim.checked_pairs());
  EXPECT_TRUE(arm.capsules().home_overlaps().empty());
  std::mt19937_64 rng(3);
  int hits = 0, floor = 0;
  for (int n = 0; n < 3000; ++n) {  // the task's box and beyond it (self-collisions need the forearm folded)
    const double r = n % 2 ? 1.7 : 3.0;
    std::uniform_real_distribution<double> u(-r, r);
    const aacher::aubo::Joints q = {u(rng), u(rng), u(rng), u(rng)};
    const std::string c = sim.collision_at(q);
    ASSERT_EQ(arm.at({q[0], q[1], q[2], q[3], 0, 0}), c) << q[0] << " " << q[1] << " " << q[2] << " " << q[3];
    hits += !c.empty();
    floor += c.find("floor") != std::string::npos;
  }
  EXPECT_GT(floor, 300);         // both kinds occur, so the agreement means something
  EXPECT_GT(hits - floor, 100);
}

TEST(Capsules, HeldWristJointsMoveTheirCapsules) {
  const ArmCollisions arm(aacher::aubo::default_urdf(), {0, 1, 2, 3});
  // Forearm folded down with the wrist pointing at the floor: free with wrist2 at 0, not with the wrist turned
  // so that wrist3 hangs lower, or the other way round; at least the verdict depends on the held joints.
  bool differs = false;
  for (double q2 = 0.5; q2 <= 1.7 && !differs; q2 += 0.05)
    for (double w = -3.0; w <= 3.0 && !differs; w += 0.25)
      differs = arm.at({0, q2, -1.2, 0, 0, 0}) != arm.at({0, q2, -1.2, 0, w, 0});
  EXPECT_TRUE(differs);
}

TEST(Capsules, BadModelsAreRefusedWithTheName) {
  EXPECT_THROW(ArmCollisions("/nonexistent/aubo.urdf", {0, 1, 2, 3}), std::exception);
  EXPECT_THROW(ArmCollisions(aacher::aubo::default_urdf(), {0, 1, 2, 7}), std::invalid_argument);
}

}  // namespace
