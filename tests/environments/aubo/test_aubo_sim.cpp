// The AUBO-i5 description and its Simbody model: forward kinematics against a closed form, the servos, gravity,
// the collision model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "aacher/robots/model.hpp"
#include "aubo_sim.hpp"

using aacher::aubo::AuboSim;
using aacher::aubo::Joints;
using aacher::aubo::SimOptions;

namespace {

const std::string kUrdf = AACHER_AUBO_URDF;

// Flange (wrist3_Link origin) position of the AUBO-i5, derived by hand from the joint origins: the shoulder
// yaw q1 turns the arm plane; in it, with d(phi) = cos(phi) z + sin(phi) x_s, the upper arm (0.408 m) points
// along d(q2), the forearm (0.376 m) along d(q2 - q3), the wrist2 offset (0.1025 m) along d(q2 - q3 + q4);
// the lateral offsets 0.1215 m (shoulder) and 0.094 m (wrist3, turned by q5) lie along y_s.
Eigen::Vector3d flange_closed_form(const std::array<double, 6> &q) {
  const double q1 = q[0], q2 = q[1], q3 = q[2], q4 = q[3], q5 = q[4];
  const Eigen::Vector3d ys(std::sin(q1), -std::cos(q1), 0), xs(-std::cos(q1), -std::sin(q1), 0), z(0, 0, 1);
  auto d = [&](double phi) -> Eigen::Vector3d { return std::cos(phi) * z + std::sin(phi) * xs; };
  const double p4 = q2 - q3 + q4;
  return Eigen::Vector3d(0, 0, 0.122) + 0.1215 * ys + 0.408 * d(q2) + 0.376 * d(q2 - q3) + 0.1025 * d(p4) +
         0.094 * (std::sin(q5) * d(p4 - M_PI / 2) + std::cos(q5) * ys);
}

SimOptions options() {
  SimOptions o;
  o.urdf = kUrdf;
  return o;
}

double max_abs(const Joints &a) {
  double m = 0;
  for (double v : a) m = std::max(m, std::abs(v));
  return m;
}

}  // namespace

TEST(Description, LoadsWithTheFacts) {
  const aacher::robots::RobotModel m = aacher::robots::load_urdf(kUrdf);
  EXPECT_EQ(m.links.size(), 7u);
  ASSERT_EQ(m.movable_joints().size(), 6u);
  const int upper = m.joint_index("upperArm_joint"), w1 = m.joint_index("wrist1_joint");
  ASSERT_GE(upper, 0);
  ASSERT_GE(w1, 0);
  EXPECT_DOUBLE_EQ(m.joints[upper].effort, 133);
  EXPECT_DOUBLE_EQ(m.joints[upper].velocity, 2.5964);
  EXPECT_DOUBLE_EQ(m.joints[w1].effort, 13.5);
  EXPECT_DOUBLE_EQ(m.joints[w1].velocity, 3.1105);
  const auto &ua = m.links[m.link_index("upperArm_Link")];
  EXPECT_DOUBLE_EQ(ua.inertial.mass, 10.836261);
  EXPECT_NEAR(ua.inertial.inertia(1, 1), 0.432805, 1e-12);
  for (const auto &link : m.links) {
    EXPECT_FALSE(link.visuals.empty()) << link.name;
    ASSERT_FALSE(link.collisions.empty()) << link.name;
    ASSERT_TRUE(link.collisions[0].mesh) << link.name;
    EXPECT_GT(link.collisions[0].mesh->triangles.size(), 10u) << link.name;
  }
}

TEST(Kinematics, FlangeAtHome) {
  const aacher::robots::RobotModel m = aacher::robots::load_urdf(kUrdf);
  const auto poses = m.link_poses(std::vector<double>(6, 0.0));
  const Eigen::Vector3d flange = poses[m.link_index("wrist3_Link")].translation();
  EXPECT_NEAR(flange.x(), 0.0, 1e-12);
  EXPECT_NEAR(flange.y(), -0.2155, 1e-12);
  EXPECT_NEAR(flange.z(), 1.0085, 1e-12);
  // The tool axis (wrist3 z) points along -y at home.
  EXPECT_NEAR(poses[m.link_index("wrist3_Link")].linear().col(2).dot(Eigen::Vector3d(0, -1, 0)), 1.0, 1e-12);
}

TEST(Kinematics, LoaderMatchesClosedForm) {
  const aacher::robots::RobotModel m = aacher::robots::load_urdf(kUrdf);
  const int flange = m.link_index("wrist3_Link");
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::vector<std::array<double, 6>> qs = {{M_PI / 2, 0, 0, 0, 0, 0}, {0, M_PI / 2, 0, 0, 0, 0},
                                           {0, 0, M_PI / 2, 0, 0, 0}, {0, 0, 0, M_PI / 2, M_PI / 2, 1}};
  for (int k = 0; k < 20; ++k) qs.push_back({u(gen), u(gen), u(gen), u(gen), u(gen), u(gen)});
  for (const auto &q : qs) {
    const Eigen::Vector3d p = m.link_poses(std::vector<double>(q.begin(), q.end()))[flange].translation();
    EXPECT_LT((p - flange_closed_form(q)).norm(), 1e-12) << q[0] << " " << q[1] << " " << q[2] << " " << q[3];
  }
  // A hand check of one pose: upper arm horizontal along -x (q2 = pi/2), the rest straight.
  const Eigen::Vector3d p = flange_closed_form({0, M_PI / 2, 0, 0, 0, 0});
  EXPECT_NEAR(p.x(), -(0.408 + 0.376 + 0.1025), 1e-12);
  EXPECT_NEAR(p.y(), -0.2155, 1e-12);
  EXPECT_NEAR(p.z(), 0.122, 1e-12);
}

TEST(Kinematics, SimbodyModelMatchesClosedForm) {
  AuboSim sim(options());
  const std::vector<Joints> qs = {{0, 0, 0, 0}, {0.3, -1.2, 0.7, 1.5}, {-1.6, 1.1, -1.6, -0.4}, {1.0, 0.5, 1.5, 0}};
  for (const Joints &q : qs) {
    sim.set_state(q);
    EXPECT_LT((sim.link_pose("wrist3_Link").translation() - flange_closed_form({q[0], q[1], q[2], q[3], 0, 0})).norm(),
              1e-9);
    EXPECT_LT(max_abs({sim.q()[0] - q[0], sim.q()[1] - q[1], sim.q()[2] - q[2], sim.q()[3] - q[3]}), 1e-15);
  }
}

TEST(Servo, ReachesTargetInExpectedTimeWithinLimits) {
  AuboSim sim(options());
  sim.set_state({0, 0, 0, 0});
  const Joints target = {0.8, 0.6, -0.6, 0.8};
  const Joints effort = sim.effort_limits(), vmax = sim.velocity_limits();
  double reached_at = -1;
  for (int k = 0; k < 40; ++k) {  // 2 s
    sim.command(target);
    sim.advance();
    const Joints tau = sim.applied_torques(), qd = sim.qdot();
    for (int j = 0; j < 4; ++j) {
      EXPECT_LE(std::abs(tau[j]), effort[j] * (1 + 1e-6)) << "joint " << j << " t " << sim.time();
      EXPECT_LE(std::abs(qd[j]), vmax[j] * 1.05) << "joint " << j << " t " << sim.time();
    }
    double err = 0;
    for (int j = 0; j < 4; ++j) err = std::max(err, std::abs(sim.q()[j] - target[j]));
    if (err < 0.005 && reached_at < 0) reached_at = sim.time();
  }
  // The shoulder moves 0.8 rad at <= 2.5964 rad/s: not before 0.31 s; with the 15/s position loop it settles
  // within about 0.6 s more.
  std::printf("servo: 0.8 rad step reached (|e| < 0.005) at %.2f s\n", reached_at);
  EXPECT_GE(reached_at, 0.8 / 2.5964);
  EXPECT_LE(reached_at, 1.0);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(sim.q()[j], target[j], 1e-3);
  EXPECT_LT(max_abs(sim.qdot()), 1e-3);
}

TEST(Servo, HoldsAgainstGravityAtRest) {
  AuboSim sim(options());
  const Joints q = {0.4, 1.5, 0.3, -0.5};  // upper arm near horizontal: the largest gravity load
  sim.set_state(q);
  for (int k = 0; k < 20; ++k) {
    sim.command(q);
    sim.advance();
  }
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(sim.q()[j], q[j], 1e-6);
  // It needs real torque to hold: about 60 N m at the shoulder lift.
  EXPECT_GT(std::abs(sim.applied_torques()[1]), 40.0);
}

TEST(Servo, TracksRampsLikeTheEnvCommandsThem) {
  AuboSim sim(options());
  sim.set_state({0, 0, 0, 0});
  Joints target{};
  double worst = 0;
  for (int k = 0; k < 20; ++k) {  // 0.085 rad per 0.05 s on every joint: the env's largest action
    for (double &t : target) t += 0.085;
    sim.command(target);
    sim.advance();
    if (k >= 5)
      for (int j = 0; j < 4; ++j) worst = std::max(worst, std::abs(sim.q()[j] - target[j]));
  }
  std::printf("servo: worst lag on 1.7 rad/s ramps %.4f rad\n", worst);
  EXPECT_LT(worst, 0.02);  // lag after the start-up transient, rad
}

TEST(Gravity, ArmFallsWithServosOff) {
  SimOptions o = options();
  o.servo = false;
  AuboSim sim(o);
  sim.set_state({0, 0.3, 0, 0});  // upper arm tilted 0.3 rad towards -x
  const double e0 = sim.energy();
  const double z0 = sim.link_pose("wrist3_Link").translation().z();
  for (int k = 0; k < 6; ++k) sim.advance();  // 0.3 s
  EXPECT_GT(sim.q()[1], 0.45);  // it keeps falling the way it leans
  EXPECT_GT(sim.qdot()[1], 0.5);
  EXPECT_LT(sim.link_pose("wrist3_Link").translation().z(), z0 - 0.1);
  // Free fall converts potential into kinetic energy and conserves the sum (to the integrator's accuracy).
  EXPECT_NEAR(sim.energy(), e0, 1e-3 * std::abs(e0));
  // Servos off means no joint torque at all.
  EXPECT_LT(max_abs(sim.applied_torques()), 1e-6);
  // With servos on, the same start holds still.
  AuboSim held(options());
  held.set_state({0, 0.3, 0, 0});
  for (int k = 0; k < 6; ++k) {
    held.command({0, 0.3, 0, 0});
    held.advance();
  }
  EXPECT_NEAR(held.q()[1], 0.3, 1e-6);
}

TEST(Simulation, DeterministicAfterReset) {
  AuboSim sim(options());
  auto run = [&] {
    sim.set_state({0.1, -0.2, 0.3, -0.4});
    Joints t = {0.1, -0.2, 0.3, -0.4};
    std::vector<double> out;
    for (int k = 0; k < 30; ++k) {
      t = {t[0] + 0.08, t[1] - 0.05 * std::sin(k), t[2] + 0.07, t[3] - 0.085};
      sim.command(t);
      sim.advance();
      for (double v : sim.q()) out.push_back(v);
    }
    return out;
  };
  const auto a = run();
  for (int k = 0; k < 7; ++k) {
    sim.command({1, 1, 1, 1});
    sim.advance();
  }
  const auto b = run();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << i;  // bit for bit
}

TEST(Collision, CapsuleFitRecoversGeneratedCapsule) {
  const aacher::robots::RobotModel m = aacher::robots::load_urdf(kUrdf);
  // upperArm_Link_0.obj is the capsule (0,0,0)-(0.408,0,0), r = 0.06 (make_meshes.py).
  const auto c = aacher::aubo::fit_capsule(m.links[m.link_index("upperArm_Link")].collisions[0]);
  EXPECT_NEAR(c.radius, 0.06, 1e-5);
  const double len = (c.p1 - c.p0).norm();
  EXPECT_NEAR(len, 0.408, 1e-5);
  EXPECT_NEAR(std::min(c.p0.x(), c.p1.x()), 0.0, 1e-5);
  EXPECT_NEAR(std::abs(c.p0.y()) + std::abs(c.p0.z()), 0.0, 1e-5);
}

TEST(Collision, SegmentDistance) {
  using V = Eigen::Vector3d;
  EXPECT_NEAR(aacher::aubo::segment_distance(V(0, 0, 0), V(1, 0, 0), V(0.5, 1, -1), V(0.5, 1, 1)), 1.0, 1e-12);
  EXPECT_NEAR(aacher::aubo::segment_distance(V(0, 0, 0), V(1, 0, 0), V(2, 0, 0), V(3, 0, 0)), 1.0, 1e-12);
  EXPECT_NEAR(aacher::aubo::segment_distance(V(0, 0, 0), V(1, 0, 0), V(0, 2, 0), V(1, 2, 0)), 2.0, 1e-12);
  EXPECT_NEAR(aacher::aubo::segment_distance(V(0, 0, 0), V(0, 0, 0), V(-1, 1, 0), V(1, 1, 0)), 1.0, 1e-12);
}

TEST(Collision, HomeIsFreeFloorAndSelfAreDetected) {
  AuboSim sim(options());
  EXPECT_EQ(sim.capsules().size(), 8u);
  // Groups: base | shoulder (2 capsules) | upperArm | foreArm | wrist1+2+3 (welded). Pairs not across one
  // driven joint: base-upperArm, base-foreArm, base-wrist x3, shoulder x2 - foreArm, shoulder x2 - wrist x3,
  // upperArm - wrist x3 = 1 + 1 + 3 + 2 + 6 + 3 = 16, none touching at home.
  EXPECT_EQ(sim.checked_pairs(), 16u);
  EXPECT_TRUE(sim.home_overlaps().empty()) << sim.home_overlaps().front();
  EXPECT_EQ(sim.collision_at({0, 0, 0, 0}), "");
  EXPECT_EQ(sim.collision_at({-0.503, 0.605, -1.676, 1.391}), "");  // the fixed goal of AuboReachFixed
  // Upper arm nearly horizontal, forearm folded down past vertical: the wrist goes through the floor.
  const std::string floor = sim.collision_at({0, 1.6, -1.6, 0});
  EXPECT_NE(floor.find("with floor"), std::string::npos) << floor;
  // Within the task's +-1.7 rad the coarse model has no reachable self-collision (sampled: about 15 % of
  // configurations touch the floor, none touch themselves); beyond it, folding the forearm back does.
  const std::string fold = sim.collision_at({0, -0.5, 2.9, 0});
  EXPECT_TRUE(fold.find("Link with ") != std::string::npos && fold.find("floor") == std::string::npos) << fold;
  bool wrist_hit = false;  // the wrist capsules take part: some fold brings the wrist onto the arm
  for (double q3 = 2.5; q3 <= 3.04 && !wrist_hit; q3 += 0.02)
    for (double q4 = -3.04; q4 <= 3.04 && !wrist_hit; q4 += 0.1) {
      const std::string c = sim.collision_at({0, 0, q3, q4});
      wrist_hit = c.find("wrist") != std::string::npos && c.find("floor") == std::string::npos;
    }
  EXPECT_TRUE(wrist_hit);
  // collision_at leaves the simulated state alone.
  sim.set_state({0.2, 0, 0, 0});
  (void)sim.collision_at({0, 1.6, -1.6, 0});
  EXPECT_EQ(sim.q()[0], 0.2);
  EXPECT_EQ(sim.collision(), "");
}
