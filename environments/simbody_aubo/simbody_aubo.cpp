// Env plugin `simbody_aubo`: AuboReach and AuboReachFixed, the AUBO-i5 joint-space reach task of the AACHER
// paper, with the arm's dynamics simulated in Simbody (see README.md).
#include <aacher/plugin.hpp>
#include <aacher/render.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "aacher/robots/render.hpp"
#include "aubo_reach.hpp"
#include "aubo_sim.hpp"

namespace {

using aacher::aubo::Joints;
using aacher::aubo::kDriven;
using aacher::aubo_reach::kFixedGoal;
using aacher::aubo_reach::kRange;
using aacher::aubo_reach::Rng;

// A fixed camera on the arm, as Gymnasium's Fetch camera looks at its arm: from the front right, a little above.
aacher::robots::Camera aubo_camera() {
  aacher::robots::Camera c;
  c.lookat = Eigen::Vector3d(0, 0, 0.5);
  c.distance = 2.6;
  c.azimuth = 132;
  c.elevation = -14;
  return c;
}

class AuboReach : public aacher::sdk::GoalEnv, public aacher::sdk::Renderable {
 public:
  AuboReach(const aacher::sdk::Settings &s, bool fixed_goal)
      : fixed_goal_(fixed_goal),
        spaces_(s.get_float("max_u"), static_cast<uint32_t>(s.get_int("max_steps"))),
        reward_(aacher::aubo_reach::make_reward(s)) {
    aacher::aubo::SimOptions o;
    o.urdf = aacher::aubo::urdf_file(s.get_string("urdf"));
    o.period = s.get_float("control_period");
    o.integrator = s.get_string("integrator");
    o.accuracy = s.get_float("accuracy");
    o.fixed_step = s.get_float("fixed_step");
    o.servo = s.get_bool("servo");
    max_u_ = s.get_float("max_u");
    collisions_ = s.get_bool("collisions");
    physics_ = s.get_bool("physics");
    max_steps_ = static_cast<uint32_t>(s.get_int("max_steps"));
    if (fixed_goal_) goal_ = aacher::aubo_reach::joints_setting(s, "goal");
    try {
      sim_ = std::make_unique<aacher::aubo::AuboSim>(o);
    } catch (const std::exception &e) {
      throw aacher::sdk::Error(AACHER_IO_ERROR, std::string("setting 'urdf' = '") + o.urdf + "': " + e.what());
    }
    const Joints lo = sim_->lower_limits(), hi = sim_->upper_limits();
    for (int j = 0; j < kDriven; ++j) {
      lo_[j] = std::max(aacher::aubo_reach::kLower[j], lo[j]);
      hi_[j] = std::min(aacher::aubo_reach::kUpper[j], hi[j]);
    }
    if (fixed_goal_ && collisions_) {
      const std::string c = sim_->collision_at(goal_);
      if (!c.empty()) throw std::invalid_argument("setting 'goal' puts the arm in collision: " + c);
    }
    render_table_ = aacher::sdk::render_table(o.period);
    const aacher::robots::RobotModel &m = sim_->model();
    for (int j : m.movable_joints()) {
      int driven = -1;
      for (int k = 0; k < kDriven; ++k)
        if (m.joints[j].name == aacher::aubo::kDrivenJoints[k]) driven = k;
      movable_driven_.push_back(driven);
    }
    flange_link_ = m.link_index("wrist3_Link");
    if (flange_link_ < 0) throw std::invalid_argument("setting 'urdf' = '" + o.urdf + "': no link 'wrist3_Link'");
  }

  const aacher_env_spec &spec() const override { return spaces_.spec(); }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<aacher::sdk::GoalReward> make_reward() const override {
    return std::make_unique<aacher::sdk::DistanceReward>(reward_);
  }
  const void *extension(const char *id) override {
    return std::strcmp(id, AACHER_RENDER_EXTENSION) == 0 ? &render_table_ : nullptr;
  }

  // The floor, the arm, and the goal as a red sphere where the goal configuration puts the tool flange.
  void render(uint32_t width, uint32_t height, uint8_t *rgb) override {
    if (!started_) throw aacher::sdk::Error(AACHER_ERROR, "render before the first reset");
    const aacher::robots::RobotModel &m = sim_->model();
    aacher::robots::RenderList list;
    list.floor(Eigen::Vector3d::Zero(), 2.0, 0.25, {0.55f, 0.57f, 0.6f}, {0.45f, 0.47f, 0.5f});
    list.robot(m, m.link_poses(movable_q(physics_ ? sim_->q() : kinematic_q_)));
    list.sphere(m.link_poses(movable_q(goal_))[flange_link_].translation(), 0.03, {1.0f, 0.0f, 0.0f});
    list.draw(aubo_camera(), width, height, rgb);
  }

  void reset(uint64_t seed, float *const *obs) override {
    aacher::aubo_reach::require_buffers(obs, "reset");
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    if (!fixed_goal_) goal_ = sample();
    const Joints start = sample();
    sim_->set_state(start);
    target_ = kinematic_q_ = start;
    steps_ = 0;
    done_ = false;
    started_ = true;
    write(obs);
  }

  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    aacher::aubo_reach::require_buffers(obs, "step");
    if (done_) throw std::logic_error("step after the episode ended: call reset first");
    for (int j = 0; j < kDriven; ++j)
      target_[j] = std::clamp(target_[j] + aacher::aubo_reach::target_change(action[j], max_u_), lo_[j], hi_[j]);
    if (physics_) {
      sim_->command(target_);
      sim_->advance();
    } else {
      kinematic_q_ = target_;  // the authors' NumPy env: the arm is where it was told to be
    }
    ++steps_;
    write(obs);
    aacher::aubo_reach::score(reward_, obs, r);
    r.truncated = steps_ >= max_steps_ ? 1 : 0;
    r.info = nullptr;
    if (collisions_) {
      const std::string c = physics_ ? sim_->collision() : sim_->collision_at(kinematic_q_);
      if (!c.empty()) {
        info_ = "{\"reason\":\"collision: " + c + "\"}";
        r.info = info_.c_str();
        r.truncated = 1;
      }
    }
    done_ = r.truncated != 0;
  }

 private:
  // Uniform in the joint range; with collisions on, configurations in collision are drawn again.
  Joints sample() {
    return aacher::aubo_reach::sample_free(rng_, lo_, hi_, [this](const Joints &q) {
      return collisions_ && !sim_->collision_at(q).empty();
    });
  }

  // Every movable joint of the model: the driven ones from q, the held wrist joints at 0.
  std::vector<double> movable_q(const Joints &q) const {
    std::vector<double> out;
    for (int d : movable_driven_) out.push_back(d >= 0 ? q[d] : 0.0);
    return out;
  }

  void write(float *const *obs) const {
    aacher::aubo_reach::write_observation(physics_ ? sim_->q() : kinematic_q_, goal_, obs);
  }

  bool fixed_goal_;
  aacher::aubo_reach::Spaces spaces_;
  std::unique_ptr<aacher::aubo::AuboSim> sim_;
  double max_u_ = 1.7;
  bool collisions_ = true;
  bool physics_ = true;
  Joints kinematic_q_{};
  uint32_t max_steps_ = 50;
  aacher::sdk::DistanceReward reward_;
  Joints goal_{}, target_{}, lo_{}, hi_{};
  Rng rng_;
  uint32_t steps_ = 0;
  bool done_ = true;
  std::string info_;
  bool started_ = false;  // reset at least once: there is a state to draw
  std::vector<int> movable_driven_;  // per movable model joint: its driven index, or -1 (held at 0)
  int flange_link_ = -1;
  aacher_render render_table_{};
};

const char *const kIntegrators[] = {"rk_merson", "semi_explicit_euler"};

// Settings shared by both ids; AuboReachFixed adds `goal`.
#define AUBO_COMMON_PARAMS                                                                                       \
  P::param_string("urdf", aacher::aubo::default_urdf(), nullptr, 0, "path of the AUBO-i5 URDF"),                          \
      AUBO_REACH_TASK_PARAMS,                                                                                    \
      P::param_bool("collisions", true, "detect self and floor collisions; they truncate the episode"),           \
      P::param_bool("servo", true, "joint servos on; false leaves the arm to gravity (a test path)"),            \
      P::param_bool("physics", true, "true: Simbody dynamics; false: kinematic, q = target each step (authors' env)"), \
      P::param_int("max_steps", 50, 1, 100000, "steps per episode (truncated there)"),                           \
      P::param_float("control_period", 0.1, 1e-3, 1.0, "simulated time per step, s (why 0.1: README.md)"),       \
      P::param_string("integrator", "rk_merson", kIntegrators, 2,                                                \
                      "rk_merson: error-controlled (accuracy); semi_explicit_euler: steps of fixed_step"),       \
      P::param_float("accuracy", 1e-3, 1e-10, 1e-1, "rk_merson relative accuracy"),                              \
      P::param_float("fixed_step", 0.002, 1e-5, 0.05, "semi_explicit_euler step, s")

namespace P = aacher::sdk;
const aacher_param kReachParams[] = {AUBO_COMMON_PARAMS};
const aacher_param kFixedParams[] = {
    AUBO_COMMON_PARAMS,
    P::param_list("goal", kFixedGoal, kDriven, -kRange, kRange, "the fixed goal, rad (4 joints)"),
};

const char *const kDocs[2] = {
    "AUBO-i5 joint-space reach (Simbody): random start and goal in [-1.7, 1.7]^4",
    "AUBO-i5 joint-space reach (Simbody) to the fixed goal [-0.503, 0.605, -1.676, 1.391]"};

const aacher::sdk::Registry &registry() {
  static const aacher::sdk::Registry r =
      aacher::aubo_reach::registry_of<AuboReach>(0, kDocs, kReachParams, kFixedParams);
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
