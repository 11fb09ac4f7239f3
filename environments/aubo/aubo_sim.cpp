#include "aubo_sim.hpp"

#include <Simbody.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace aacher::aubo {

namespace {

constexpr double kGravity = 9.80665;  // m/s^2, along -z

SimTK::Vec3 to_simtk(const Eigen::Vector3d &v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }

SimTK::Transform to_simtk(const Eigen::Isometry3d &x) {
  SimTK::Mat33 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = x.linear()(i, j);
  return SimTK::Transform(SimTK::Rotation(r), to_simtk(x.translation()));  // re-orthonormalised
}

Eigen::Isometry3d to_eigen(const SimTK::Transform &x) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    out.translation()(i) = x.p()[i];
    for (int j = 0; j < 3; ++j) out.linear()(i, j) = x.R().asMat33()(i, j);
  }
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------------------------------------

// Joint servos, one velocity loop around one position loop per driven joint, model-based like a robot
// controller's joint-space PD:
//   r(t)   = from + (to - from) * s,  s = clamp((t - t0) / period, 0, 1)      (interpolated set-point)
//   v_ref  = clamp(v_ff + omega_p (r - q), +-velocity limit)                  (v_ff = (to - from) / period)
//   a_ref  = omega_v (v_ref - qdot)
//   tau    = b(q, qdot) + k M(q) a_ref,  each |tau_j| <= effort limit
// b is gravity (and Coriolis) compensation: the torque that holds the arm unaccelerated. M(q) a_ref makes the
// PD gains the joint-space inertia (Kd = omega_v M, Kp = omega_p Kd: symmetric positive definite, so passive).
// k in (0, 1] is the largest factor that keeps every joint within its effort limit: the acceleration is
// scaled as a whole, not clipped per joint, so a saturated heavy joint does not hand its coupling torque to
// a light one. (Clipping per joint, or diagonal gains, threw wrist1 and the yaw well past their velocity
// limits whenever the heavy joints started.)
class ServoForce : public SimTK::Force::Custom::Implementation {
 public:
  explicit ServoForce(const AuboSim::Impl &sim) : sim_(sim) {}
  void realizeTopology(SimTK::State &s) const override;
  void calcForce(const SimTK::State &s, SimTK::Vector_<SimTK::SpatialVec> &body_forces,
                 SimTK::Vector_<SimTK::Vec3> &particle_forces, SimTK::Vector &mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State &) const override { return 0; }

  // Layout of the discrete variable: from[4], to[4], t0.
  static constexpr int kT0 = 2 * kDriven, kSize = kT0 + 1;
  const SimTK::Vector &plan(const SimTK::State &s) const;
  SimTK::Vector &upd_plan(SimTK::State &s) const;

 private:
  const AuboSim::Impl &sim_;
  mutable SimTK::DiscreteVariableIndex index_;
  // scratch, sized on first use
  mutable SimTK::Vector_<SimTK::SpatialVec> gravity_;
  mutable SimTK::Vector zero_, bias_, a_ref_, m_a_;
};

// The gravity force on every body, as Simbody body forces (about the body origin, in Ground).
static void gravity_body_forces(const SimTK::SimbodyMatterSubsystem &matter, const SimTK::State &s,
                         SimTK::Vector_<SimTK::SpatialVec> &out) {
  const int nb = matter.getNumBodies();
  out.resize(nb);
  out.setToZero();
  for (SimTK::MobilizedBodyIndex b(1); b < nb; ++b) {
    const SimTK::MobilizedBody &mb = matter.getMobilizedBody(b);
    const SimTK::Vec3 f(0, 0, -kGravity * mb.getBodyMass(s));
    out[b] = SimTK::SpatialVec((mb.getBodyRotation(s) * mb.getBodyMassCenterStation(s)) % f, f);
  }
}

struct AuboSim::Impl {
  SimOptions options;
  robots::RobotModel model;
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter{system};
  SimTK::GeneralForceSubsystem forces{system};
  std::vector<SimTK::MobilizedBodyIndex> body_of_link;  // per link
  std::array<SimTK::MobilizedBodyIndex, kDriven> driven_body;
  std::array<int, kDriven> driven_joint{};
  Joints effort{}, velocity{}, lower{}, upper{};
  const ServoForce *servo = nullptr;
  std::unique_ptr<SimTK::Integrator> integ;
  long long period_count = 0;

  std::unique_ptr<CapsuleModel> capsules;  // built after the bodies: its home poses come from Simbody
  mutable SimTK::State scratch;            // for collision_at
  mutable std::vector<Eigen::Isometry3d> link_poses;

  void build();
  const std::vector<Eigen::Isometry3d> &poses(const SimTK::State &s) const;
  std::string check(const SimTK::State &s) const { return capsules->check(poses(s)); }
  Joints read_q(const SimTK::State &s) const {
    Joints q{};
    for (int j = 0; j < kDriven; ++j) q[j] = matter.getMobilizedBody(driven_body[j]).getOneQ(s, 0);
    return q;
  }
};

void ServoForce::realizeTopology(SimTK::State &s) const {
  index_ = sim_.forces.allocateDiscreteVariable(s, SimTK::Stage::Dynamics,
                                                new SimTK::Value<SimTK::Vector>(SimTK::Vector(kSize, 0.0)));
}

const SimTK::Vector &ServoForce::plan(const SimTK::State &s) const {
  return SimTK::Value<SimTK::Vector>::downcast(sim_.forces.getDiscreteVariable(s, index_)).get();
}

SimTK::Vector &ServoForce::upd_plan(SimTK::State &s) const {
  return SimTK::Value<SimTK::Vector>::updDowncast(sim_.forces.updDiscreteVariable(s, index_)).upd();
}

void ServoForce::calcForce(const SimTK::State &s, SimTK::Vector_<SimTK::SpatialVec> &,
                           SimTK::Vector_<SimTK::Vec3> &, SimTK::Vector &mobility_forces) const {
  if (!sim_.options.servo) return;
  const SimTK::SimbodyMatterSubsystem &matter = sim_.matter;
  const int nu = s.getNU();
  zero_.resize(nu);
  zero_ = 0;
  a_ref_.resize(nu);
  a_ref_ = 0;
  // b(q, qdot): the generalised force that gives zero acceleration under gravity.
  gravity_body_forces(matter, s, gravity_);
  matter.calcResidualForceIgnoringConstraints(s, zero_, gravity_, zero_, bias_);

  const SimTK::Vector &p = plan(s);
  const double period = sim_.options.period;
  const double frac = std::clamp((s.getTime() - p[kT0]) / period, 0.0, 1.0);
  std::array<int, kDriven> u{};
  for (int j = 0; j < kDriven; ++j) {
    const SimTK::MobilizedBody &mb = matter.getMobilizedBody(sim_.driven_body[j]);
    u[j] = mb.getFirstUIndex(s);
    const double from = p[j], to = p[kDriven + j];
    const double ref = from + (to - from) * frac;
    const double v_ff = frac < 1.0 ? (to - from) / period : 0.0;
    const double v_ref = std::clamp(v_ff + sim_.options.omega_p * (ref - mb.getOneQ(s, 0)), -sim_.velocity[j],
                                    sim_.velocity[j]);
    a_ref_[u[j]] = sim_.options.omega_v * (v_ref - mb.getOneU(s, 0));
  }
  matter.multiplyByM(s, a_ref_, m_a_);
  double k = 1.0;
  for (int j = 0; j < kDriven; ++j) {
    const double b = bias_[u[j]], m = m_a_[u[j]], limit = sim_.effort[j];
    if (b + k * m > limit) k = std::max(0.0, (limit - b) / m);
    if (b + k * m < -limit) k = std::max(0.0, (-limit - b) / m);
  }
  for (int j = 0; j < kDriven; ++j) {
    const double tau = std::clamp(bias_[u[j]] + k * m_a_[u[j]], -sim_.effort[j], sim_.effort[j]);
    matter.getMobilizedBody(sim_.driven_body[j]).applyOneMobilityForce(s, 0, tau, mobility_forces);
  }
}

void AuboSim::Impl::build() {
  model = robots::load_urdf(options.urdf);
  for (int j = 0; j < kDriven; ++j) {
    const int ji = model.joint_index(kDrivenJoints[j]);
    if (ji < 0) throw std::runtime_error(options.urdf + ": no joint named '" + kDrivenJoints[j] + "'");
    const robots::Joint &joint = model.joints[ji];
    if (joint.type != robots::Joint::Type::Revolute && joint.type != robots::Joint::Type::Continuous)
      throw std::runtime_error(options.urdf + ": joint '" + joint.name + "' is not revolute");
    if (!joint.has_limits || joint.effort <= 0 || joint.velocity <= 0)
      throw std::runtime_error(options.urdf + ": joint '" + joint.name + "' needs effort and velocity limits");
    driven_joint[j] = ji;
    effort[j] = joint.effort;
    velocity[j] = joint.velocity;
    lower[j] = joint.type == robots::Joint::Type::Continuous ? -INFINITY : joint.lower;
    upper[j] = joint.type == robots::Joint::Type::Continuous ? INFINITY : joint.upper;
  }

  body_of_link.assign(model.links.size(), SimTK::MobilizedBodyIndex());
  body_of_link[model.root_link] = SimTK::GroundIndex;  // the base is bolted to the floor
  for (int ji = 0; ji < static_cast<int>(model.joints.size()); ++ji) {
    const robots::Joint &joint = model.joints[ji];
    const robots::Link &child = model.links[joint.child_link];
    SimTK::MassProperties mass(0, SimTK::Vec3(0), SimTK::Inertia(0));
    if (child.has_inertial) {
      const robots::Inertial &in = child.inertial;
      const Eigen::Matrix3d r = in.origin.linear();
      const Eigen::Matrix3d ic = r * in.inertia * r.transpose();  // about the COM, in link axes
      SimTK::Mat33 m;
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) m(a, b) = 0.5 * (ic(a, b) + ic(b, a));
      const SimTK::Vec3 com = to_simtk(in.origin.translation());
      mass = SimTK::MassProperties(in.mass, com, SimTK::Inertia(m).shiftFromMassCenter(-com, in.mass));
    }
    SimTK::Body::Rigid body(mass);
    const int driven = static_cast<int>(std::find(driven_joint.begin(), driven_joint.end(), ji) - driven_joint.begin());
    if (driven < kDriven) {
      // Pin turns about the common z of its F and M frames: align that z with the URDF axis.
      const SimTK::Rotation align(SimTK::UnitVec3(to_simtk(joint.axis)), SimTK::ZAxis);
      const SimTK::Transform x_pj = to_simtk(joint.origin);
      SimTK::MobilizedBody::Pin pin(matter.updMobilizedBody(body_of_link[joint.parent_link]),
                                    SimTK::Transform(x_pj.R() * align, x_pj.p()), body,
                                    SimTK::Transform(align, SimTK::Vec3(0)));
      body_of_link[joint.child_link] = pin.getMobilizedBodyIndex();
      driven_body[driven] = pin.getMobilizedBodyIndex();
    } else {
      // Fixed joints and the held wrist joints (at 0): welded.
      SimTK::MobilizedBody::Weld weld(matter.updMobilizedBody(body_of_link[joint.parent_link]),
                                      to_simtk(joint.origin), body, SimTK::Transform());
      body_of_link[joint.child_link] = weld.getMobilizedBodyIndex();
    }
  }
  SimTK::Force::UniformGravity gravity(forces, matter, SimTK::Vec3(0, 0, -kGravity));
  auto *servo_impl = new ServoForce(*this);
  servo = servo_impl;
  SimTK::Force::Custom servo_force(forces, servo_impl);  // the force subsystem owns both
  system.realizeTopology();
  scratch = system.getDefaultState();

  if (options.integrator == "rk_merson") {
    integ = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
    integ->setAccuracy(options.accuracy);
  } else if (options.integrator == "semi_explicit_euler") {
    integ = std::make_unique<SimTK::SemiExplicitEulerIntegrator>(system, options.fixed_step);
  } else {
    throw std::runtime_error("unknown integrator '" + options.integrator + "'");
  }
  integ->setAllowInterpolation(false);  // stop exactly at each period's end: the state we hand on is real
  // The capsules, with q = 0 (a safe pose of the real arm) as the home pose; the held joints are welded.
  SimTK::State home = system.getDefaultState();
  system.realize(home, SimTK::Stage::Position);
  capsules = std::make_unique<CapsuleModel>(model, std::vector<int>(driven_joint.begin(), driven_joint.end()),
                                            poses(home));
}

// World pose of every link in state s (realised to Position).
const std::vector<Eigen::Isometry3d> &AuboSim::Impl::poses(const SimTK::State &s) const {
  link_poses.resize(model.links.size());
  for (size_t l = 0; l < model.links.size(); ++l)
    link_poses[l] = to_eigen(matter.getMobilizedBody(body_of_link[l]).getBodyTransform(s));
  return link_poses;
}

// ------------------------------------------------------------------------------------------------------------

AuboSim::AuboSim(const SimOptions &options) : impl_(std::make_unique<Impl>()) {
  if (!(options.period > 0)) throw std::runtime_error("control period must be > 0");
  impl_->options = options;
  impl_->build();
  set_state(Joints{});
}

AuboSim::~AuboSim() = default;

void AuboSim::set_state(const Joints &q) {
  Impl &m = *impl_;
  SimTK::State s = m.system.getDefaultState();
  s.setTime(0);
  for (int j = 0; j < kDriven; ++j) m.matter.getMobilizedBody(m.driven_body[j]).setOneQ(s, 0, q[j]);
  s.updU() = 0;
  SimTK::Vector &p = m.servo->upd_plan(s);
  for (int j = 0; j < kDriven; ++j) p[j] = p[kDriven + j] = q[j];
  p[ServoForce::kT0] = 0;
  m.integ->initialize(s);
  m.integ->resetAllStatistics();
  m.period_count = 0;
}

void AuboSim::command(const Joints &target) {
  Impl &m = *impl_;
  SimTK::State &s = m.integ->updAdvancedState();
  SimTK::Vector &p = m.servo->upd_plan(s);
  for (int j = 0; j < kDriven; ++j) {
    p[j] = p[kDriven + j];
    p[kDriven + j] = target[j];
  }
  p[ServoForce::kT0] = s.getTime();
  m.integ->reinitialize(SimTK::Stage::Dynamics, false);  // the forces change discontinuously here
}

void AuboSim::advance() {
  Impl &m = *impl_;
  ++m.period_count;
  const double t_end = static_cast<double>(m.period_count) * m.options.period;
  while (m.integ->getTime() < t_end) m.integ->stepTo(t_end);
}

Joints AuboSim::q() const { return impl_->read_q(impl_->integ->getState()); }

Joints AuboSim::qdot() const {
  Joints u{};
  for (int j = 0; j < kDriven; ++j)
    u[j] = impl_->matter.getMobilizedBody(impl_->driven_body[j]).getOneU(impl_->integ->getState(), 0);
  return u;
}

Joints AuboSim::target() const {
  const SimTK::Vector &p = impl_->servo->plan(impl_->integ->getState());
  Joints t{};
  for (int j = 0; j < kDriven; ++j) t[j] = p[kDriven + j];
  return t;
}

double AuboSim::time() const { return impl_->integ->getTime(); }

double AuboSim::energy() const {
  const SimTK::State &s = impl_->integ->getState();
  impl_->system.realize(s, SimTK::Stage::Dynamics);
  return impl_->system.calcEnergy(s);
}

Joints AuboSim::applied_torques() const {
  const Impl &m = *impl_;
  const SimTK::State &s = m.integ->getState();
  m.system.realize(s, SimTK::Stage::Acceleration);
  SimTK::Vector_<SimTK::SpatialVec> gravity;
  gravity_body_forces(m.matter, s, gravity);
  SimTK::Vector residual;
  m.matter.calcResidualForceIgnoringConstraints(s, SimTK::Vector(s.getNU(), 0.0), gravity, s.getUDot(), residual);
  Joints tau{};
  for (int j = 0; j < kDriven; ++j) tau[j] = residual[m.matter.getMobilizedBody(m.driven_body[j]).getFirstUIndex(s)];
  return tau;
}

std::string AuboSim::collision() const {
  const SimTK::State &s = impl_->integ->getState();
  impl_->system.realize(s, SimTK::Stage::Position);
  return impl_->check(s);
}

std::string AuboSim::collision_at(const Joints &q) const {
  Impl &m = *impl_;
  for (int j = 0; j < kDriven; ++j) m.matter.getMobilizedBody(m.driven_body[j]).setOneQ(m.scratch, 0, q[j]);
  m.system.realize(m.scratch, SimTK::Stage::Position);
  return m.check(m.scratch);
}

Eigen::Isometry3d AuboSim::link_pose(const std::string &link) const {
  const int l = impl_->model.link_index(link);
  if (l < 0) throw std::runtime_error("no link named '" + link + "'");
  const SimTK::State &s = impl_->integ->getState();
  impl_->system.realize(s, SimTK::Stage::Position);
  return to_eigen(impl_->matter.getMobilizedBody(impl_->body_of_link[l]).getBodyTransform(s));
}

const robots::RobotModel &AuboSim::model() const { return impl_->model; }
const std::vector<Capsule> &AuboSim::capsules() const { return impl_->capsules->capsules(); }
size_t AuboSim::checked_pairs() const { return impl_->capsules->checked_pairs(); }
const std::vector<std::string> &AuboSim::home_overlaps() const { return impl_->capsules->home_overlaps(); }
Joints AuboSim::effort_limits() const { return impl_->effort; }
Joints AuboSim::velocity_limits() const { return impl_->velocity; }
Joints AuboSim::lower_limits() const { return impl_->lower; }
Joints AuboSim::upper_limits() const { return impl_->upper; }
long long AuboSim::integrator_steps() const { return impl_->integ->getNumStepsTaken(); }

}  // namespace aacher::aubo
