// The Fetch tasks (Reach, Push, Slide, PickAndPlace) as one env plugin, after Gymnasium-Robotics' Fetch
// definitions (docs/design.md, Fetch tasks), simulated with Bullet's btMultiBody.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>

#include "aacher/fetch_observation.hpp"
#include "aacher/plugin.hpp"
#include "aacher/render.hpp"
#include "aacher/robots/data_dir.hpp"
#include "aacher/robots/render.hpp"
#include "scene.hpp"

namespace aacher::bullet_fetch {
namespace {

constexpr int kSubstepsPerStep = 20;
constexpr double kSubstepSeconds = 0.002;
constexpr double kDt = kSubstepsPerStep * kSubstepSeconds;  // seconds per env step
constexpr uint32_t kMaxSteps = 50;
constexpr double kMaxDisplacement = 0.05;  // Gymnasium's pos_ctrl scale: metres per unit action
// Gymnasium-Robotics puts the mocap on the gripper plus 0.05 a each step, and its soft weld then moves the gripper
// 0.63-0.66 of that within the step (scripts/fetch_arm_response.py on plugins/mujoco_fetch, at |a| 0.2 and 1).
// Our arm's motors carry the gripper about 4 % past a target, so a target of 0.62 x 0.05 a moves it 0.65 of it.
constexpr double kWeldFraction = 0.62;
constexpr double kTableTop = 0.4;
constexpr double kPuckTableFriction = 0.1;  // Gymnasium's slide.xml: table and puck 0.1
constexpr double kMaxLead = 0.05;  // how far the commanded grip position may run ahead of the gripper, metres
// The box the commanded grip position stays in: above the table (fingertips 2 mm clear) and within reach.
const Eigen::Vector3d kWorkspaceLow(1.05, 0.3, kTableTop + 0.022), kWorkspaceHigh(1.6, 1.2, 0.95);

struct Task {
  const char *id;
  const char *description;
  bool has_object;
  bool block_gripper;  // fingers held closed, action[3] ignored
  bool target_in_the_air;
  bool puck;
  double obj_range, target_range;
  Eigen::Vector3d target_offset;
  Eigen::Vector3d table_centre, table_half;
  Eigen::Vector3d initial_grip;  // where the grip site starts (nominal; the IK solution is used exactly)
};

const std::array<Task, 4> &tasks() {
  // clang-format off
  static const std::array<Task, 4> t = {{
      {.id = "FetchReach", .description = "Fetch arm: move the gripper to a goal position (Bullet)",
       .has_object = false, .block_gripper = true, .target_in_the_air = true, .puck = false,
       .obj_range = 0.15, .target_range = 0.15, .target_offset = {0, 0, 0},
       .table_centre = {1.3, 0.75, 0.2}, .table_half = {0.25, 0.35, 0.2}, .initial_grip = {1.34, 0.75, 0.535}},
      {.id = "FetchPush", .description = "Fetch arm: push a box to a goal on the table (Bullet)",
       .has_object = true, .block_gripper = true, .target_in_the_air = false, .puck = false,
       .obj_range = 0.15, .target_range = 0.15, .target_offset = {0, 0, 0},
       .table_centre = {1.3, 0.75, 0.2}, .table_half = {0.25, 0.35, 0.2}, .initial_grip = {1.34, 0.75, 0.425}},
      {.id = "FetchSlide", .description = "Fetch arm: hit a low-friction puck so it slides to a far goal (Bullet)",
       .has_object = true, .block_gripper = true, .target_in_the_air = false, .puck = true,
       .obj_range = 0.1, .target_range = 0.3, .target_offset = {0.4, 0, 0},
       .table_centre = {1.575, 0.75, 0.2}, .table_half = {0.525, 0.45, 0.2}, .initial_grip = {1.34, 0.75, 0.44}},
      {.id = "FetchPickAndPlace", .description = "Fetch arm: grasp a box and place it at a goal, often in the air (Bullet)",
       .has_object = true, .block_gripper = false, .target_in_the_air = true, .puck = false,
       .obj_range = 0.15, .target_range = 0.15, .target_offset = {0, 0, 0},
       .table_centre = {1.3, 0.75, 0.2}, .table_half = {0.25, 0.35, 0.2}, .initial_grip = {1.34, 0.75, 0.535}},
  }};
  // clang-format on
  return t;
}

// Uniform double in [lo, hi) from the 53 high bits: the same on every platform and library.
double uniform(std::mt19937_64 &rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Gymnasium-Robotics' default Fetch camera (fetch_env.py, DEFAULT_CAMERA_CONFIG) and MuJoCo's default fovy.
robots::Camera fetch_camera() {
  robots::Camera c;
  c.lookat = Eigen::Vector3d(1.3, 0.75, 0.55);
  c.distance = 2.5;
  c.azimuth = 132;
  c.elevation = -14;
  c.fovy = 45;
  return c;
}

class FetchEnv : public sdk::GoalEnv, public sdk::Renderable {
 public:
  FetchEnv(const Task &task, const sdk::Settings &s)
      : task_(task),
        spaces_(task.has_object ? sdk::kFetchObservationDim : sdk::kFetchReachObservationDim, 3, 4, 1.0f, kMaxSteps),
        reward_(3, s.get_string("reward_type") == "dense", s.get_float("distance_threshold")) {
    accumulated_ = s.get_string("grip_command") == "accumulated";
    const std::string urdf = robots::data_file(s.get_string("urdf"), sdk::this_library_file());
    try {
      model_ = robots::load_urdf(urdf);
    } catch (const robots::LoadError &e) {
      throw sdk::Error(AACHER_IO_ERROR, std::string("setting 'urdf': ") + e.what());
    }
    try {
      chain_ = make_chain(model_, "grip_site");
    } catch (const std::runtime_error &e) {
      throw sdk::Error(AACHER_INVALID_ARGUMENT, std::string("setting 'urdf': ") + e.what());
    }
    base_ = Eigen::Isometry3d::Identity();
    base_.translation() = Eigen::Vector3d(0.78, 0.75, 0.0);

    SceneSpec spec;
    spec.has_object = task.has_object;
    spec.cylinder = task.puck;
    spec.object_half = task.puck ? Eigen::Vector3d(0.025, 0.025, 0.02) : Eigen::Vector3d(0.025, 0.025, 0.025);
    // Bullet multiplies the two bodies' coefficients (robot 1.0). Box 1.0 on a 0.5 table: box-table 0.5, so a
    // box pushed on its side slides rather than tips. The puck slides on the table at 0.1 whatever its own
    // coefficient, which is also the fingers' on it (Gymnasium's MuJoCo takes the larger of the two: 1.0).
    if (task.puck) {
      spec.object_friction = s.get_float("puck_friction");
      spec.table_friction = kPuckTableFriction / spec.object_friction;
    } else if (task.has_object) {
      spec.object_friction = 1.0;
      spec.table_friction = s.get_float("box_friction");
    }
    spec.floor = task.has_object && s.get_bool("floor");
    spec.table_centre = task.table_centre;
    spec.table_half = task.table_half;
    spec.robot_base = base_;
    spec.substep = kSubstepSeconds;
    spec.lock_fingers = task.block_gripper;
    object_half_ = spec.object_half;
    object_half_height_ = spec.object_half.z();
    scene_ = std::make_unique<Scene>(model_, chain_, spec);

    // The start posture: elbow up over the table, gripper down at the task's initial position.
    ArmVector seed;
    seed << 0, -0.85, 0, 1.97, 0, 0.45, 0;
    rest_q_ = solve_ik(chain_, base_, seed, task.initial_grip, gripper_down(), seed, 200);
    initial_grip_ = chain_.forward(rest_q_, base_, nullptr).translation();
    if ((initial_grip_ - task.initial_grip).norm() > 1e-3)
      throw sdk::Error(AACHER_INVALID_ARGUMENT,
                       "setting 'urdf': " + urdf + ": the arm cannot reach the start position");

    rng_.seed(0);
    for (int j : model_.movable_joints()) {
      const auto arm = std::find(chain_.joints.begin(), chain_.joints.end(), j);
      movable_source_.push_back(arm != chain_.joints.end() ? static_cast<int>(arm - chain_.joints.begin()) : -1);
    }
  }

  const aacher_env_spec &spec() const override { return spaces_.spec(); }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<sdk::GoalReward> make_reward() const override {
    return std::make_unique<sdk::DistanceReward>(reward_);
  }
  const void *extension(const char *id) override {
    return std::strcmp(id, AACHER_RENDER_EXTENSION) == 0 ? &render_table_ : nullptr;
  }

  // The floor, the table, the arm with its gripper, the box or puck, and the goal as Gymnasium's red sphere.
  void render(uint32_t width, uint32_t height, uint8_t *rgb) override {
    if (!scene_started_) throw sdk::Error(AACHER_ERROR, "render before the first reset");
    std::vector<double> q;  // movable joints in model order: the arm's from the scene, the fingers' in order
    const ArmVector arm = scene_->arm_q();
    const Eigen::Vector2d fingers = scene_->finger_q();
    int finger = 0;
    for (int source : movable_source_) q.push_back(source >= 0 ? arm[source] : fingers[std::min(finger++, 1)]);
    robots::RenderList list;
    list.floor(Eigen::Vector3d(1.0, 0.75, 0.0), 2.5, 0.25, {0.55f, 0.57f, 0.6f}, {0.45f, 0.47f, 0.5f});
    Eigen::Isometry3d table = Eigen::Isometry3d::Identity();
    table.translation() = task_.table_centre;
    list.box(table, task_.table_half, {0.62f, 0.5f, 0.38f});
    list.robot(model_, model_.link_poses(q, base_));
    if (task_.has_object) {
      Eigen::Isometry3d object = Eigen::Isometry3d::Identity();
      object.linear() = scene_->object_rot();
      object.translation() = scene_->object_pos();
      if (task_.puck)
        list.cylinder(object, object_half_.x(), object_half_.z(), {0.9f, 0.55f, 0.1f});
      else
        list.box(object, object_half_, {0.9f, 0.55f, 0.1f});
    }
    list.sphere(goal_, 0.02, {1.0f, 0.0f, 0.0f});
    list.draw(fetch_camera(), width, height, rgb);
  }

  void reset(uint64_t seed, float *const *obs) override {
    if (!obs || !obs[0] || !obs[1] || !obs[2])
      throw sdk::Error(AACHER_INVALID_ARGUMENT, "reset: NULL observation buffer");
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    SceneStart start;
    start.arm_q = rest_q_;
    start.finger_q = 0;
    if (task_.has_object) {
      Eigen::Vector2d xy = initial_grip_.head<2>();
      while ((xy - initial_grip_.head<2>()).norm() < 0.1)
        xy = initial_grip_.head<2>() + Eigen::Vector2d(uniform(rng_, -task_.obj_range, task_.obj_range),
                                                       uniform(rng_, -task_.obj_range, task_.obj_range));
      start.object_pos = Eigen::Vector3d(xy.x(), xy.y(), kTableTop + object_half_height_);
    }
    goal_ = sample_goal();
    scene_->start(start);
    scene_started_ = true;
    q_target_ = rest_q_;
    grip_target_ = initial_grip_;
    steps_ = 0;
    done_ = false;
    write_obs(obs);
  }

  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    if (done_) throw sdk::Error(AACHER_ERROR, "step after the episode was truncated: call reset first");
    if (!obs[0] || !obs[1] || !obs[2]) throw sdk::Error(AACHER_INVALID_ARGUMENT, "step: NULL observation buffer");
    double a[4];
    for (int k = 0; k < 4; ++k) a[k] = std::isfinite(action[k]) ? std::clamp(double(action[k]), -1.0, 1.0) : 0.0;

    // relative: the commanded grip position is the gripper's plus what Gymnasium's gripper covers in a step.
    // accumulated: it moves by 0.05 a from the last command, kept within 5 cm of the gripper (no
    // wind-up while blocked). Either stays inside the region the arm can reach over the table.
    const Eigen::Vector3d grip = chain_.forward(scene_->arm_q(), base_, nullptr).translation();
    const Eigen::Vector3d move(a[0], a[1], a[2]);
    if (accumulated_) {
      grip_target_ += kMaxDisplacement * move;
      grip_target_ = grip_target_.cwiseMax(grip - Eigen::Vector3d::Constant(kMaxLead))
                         .cwiseMin(grip + Eigen::Vector3d::Constant(kMaxLead));
    } else {
      grip_target_ = grip + kWeldFraction * kMaxDisplacement * move;
    }
    grip_target_ = grip_target_.cwiseMax(kWorkspaceLow).cwiseMin(kWorkspaceHigh);
    const ArmVector q_new = solve_ik(chain_, base_, q_target_, grip_target_, gripper_down(), rest_q_, 8);
    const ArmVector qd = (q_new - q_target_) / kDt;
    // Each finger's target is its opening at the start of the step plus a[3] metres, as Gymnasium sets its finger
    // position actuators (the scene clips the target to the joint's range): a[3] = 0 holds the fingers still.
    const Eigen::Vector2d finger =
        task_.block_gripper ? Eigen::Vector2d::Zero() : Eigen::Vector2d(scene_->finger_q().array() + a[3]);
    for (int k = 1; k <= kSubstepsPerStep; ++k) {
      // Joint targets ramp over the step, so the arm moves smoothly instead of jumping.
      scene_->set_targets(q_target_ + (double(k) / kSubstepsPerStep) * (q_new - q_target_), qd, finger);
      scene_->substep();
    }
    q_target_ = q_new;
    ++steps_;
    write_obs(obs);
    const float reward = reward_.reward(obs[1], obs[2]);
    r.reward = reward;
    r.success = reward_.success(obs[1], obs[2]) ? 1 : 0;
    r.terminated = 0;
    r.truncated = steps_ >= kMaxSteps ? 1 : 0;
    r.info = nullptr;
    done_ = r.truncated != 0;
  }

 private:
  Eigen::Vector3d sample_goal() {
    const double tr = task_.target_range;
    Eigen::Vector3d g =
        initial_grip_ + Eigen::Vector3d(uniform(rng_, -tr, tr), uniform(rng_, -tr, tr), uniform(rng_, -tr, tr));
    if (task_.has_object) {
      g += task_.target_offset;
      g.z() = kTableTop + object_half_height_;
      if (task_.target_in_the_air && uniform(rng_, 0, 1) < 0.5) g.z() += uniform(rng_, 0, 0.45);
    }
    return g;
  }

  // Gymnasium-Robotics' layout (aacher/fetch_observation.hpp) from the scene's state.
  void write_obs(float *const *obs) const {
    sdk::FetchState s;
    ArmJacobian J;
    const Eigen::Vector3d grip = chain_.forward(scene_->arm_q(), base_, &J).translation();
    const Eigen::Vector3d grip_velp = J.topRows<3>() * scene_->arm_qd();
    const Eigen::Vector2d fq = scene_->finger_q(), fqd = scene_->finger_qd();
    for (int k = 0; k < 3; ++k) {
      s.grip_pos[k] = grip[k];
      s.grip_velp[k] = grip_velp[k];
    }
    for (int k = 0; k < 2; ++k) {
      s.finger_q[k] = fq[k];
      s.finger_qd[k] = fqd[k];
    }
    if (task_.has_object) {
      const Eigen::Vector3d p = scene_->object_pos(), v = scene_->object_velp(), w = scene_->object_velr();
      const Eigen::Matrix3d R = scene_->object_rot();
      for (int k = 0; k < 3; ++k) {
        s.object_pos[k] = p[k];
        s.object_velp[k] = v[k];
        s.object_velr[k] = w[k];
        for (int c = 0; c < 3; ++c) s.object_rot[3 * k + c] = R(k, c);
      }
    }
    sdk::write_fetch_observation(s, task_.has_object, kDt, obs[0], obs[1]);
    for (int k = 0; k < 3; ++k) obs[2][k] = static_cast<float>(goal_[k]);
  }

  const Task &task_;
  sdk::GoalSpaces spaces_;  // observation 25 (10 without an object), goals 3, action 4 in [-1, 1]
  sdk::DistanceReward reward_;  // shared by step() and the detached reward
  robots::RobotModel model_;
  ArmChain chain_;
  Eigen::Isometry3d base_;
  std::unique_ptr<Scene> scene_;
  ArmVector rest_q_, q_target_;
  Eigen::Vector3d initial_grip_, grip_target_, goal_ = Eigen::Vector3d::Zero();
  bool accumulated_ = false;  // grip_command
  Eigen::Vector3d object_half_ = Eigen::Vector3d::Constant(0.025);  // box half extents; puck: radius, radius, half-height
  double object_half_height_ = 0.025;
  std::mt19937_64 rng_;
  uint32_t steps_ = 0;
  bool done_ = true;
  std::vector<int> movable_source_;  // per movable model joint: its arm coordinate, or -1 for a finger
  bool scene_started_ = false;
  aacher_render render_table_ = sdk::render_table(kDt);
};

const char *const kRewardTypes[] = {"sparse", "dense"};
const char *const kGripCommands[] = {"relative", "accumulated"};

// The default `urdf`: the description installed with this plugin (a build tree's: the source tree's).
const char *default_urdf() {
  static const std::string path = robots::data_dir(sdk::this_library_file()) + "/robots/fetch/fetch.urdf";
  return path.c_str();
}

// The settings of every task: Reach takes the first four, Push and PickAndPlace their box's friction and the
// floor besides, FetchSlide its puck's friction and the floor.
const aacher_param *params(const Task &t) {
  static const aacher_param kFloor = sdk::param_bool(
      "floor", true,
      "true: a floor at z = 0 (friction 1.0) catches an object that leaves the table; false: none, it falls on");
  static const aacher_param box[] = {
      sdk::param_string("reward_type", "sparse", kRewardTypes, 2,
                        "sparse: -(d > distance_threshold); dense: -d (d in metres)"),
      sdk::param_float("distance_threshold", 0.05, 1e-4, 1.0, "goal distance counted as success, metres"),
      sdk::param_string("urdf", default_urdf(), nullptr, 0,
                        "the Fetch-like arm description (URDF with meshes); a relative path is looked up in the "
                        "working directory, then in the data folder (share/aacher)"),
      sdk::param_string("grip_command", "relative", kGripCommands, 2,
                        "relative: the grip target is the gripper's position + 0.62 x 0.05 m x a (so the gripper moves "
                        "as Gymnasium's does); accumulated: the target moves by 0.05 m x a from the last target, "
                        "within 5 cm of the gripper"),
      sdk::param_float("box_friction", 0.5, 0.1, 2.0, "the box-table friction coefficient (fingers-box stays 1.0)"),
      kFloor,
  };
  static const aacher_param puck[] = {
      box[0], box[1], box[2], box[3],
      sdk::param_float("puck_friction", 1.0, 0.1, 2.0,
                       "the puck's friction coefficient, so the fingers' on it; puck-table stays 0.1"),
      kFloor,
  };
  return t.puck ? puck : box;
}

const sdk::Registry &registry() {
  static const sdk::Registry r = [] {
    sdk::Registry reg;
    for (const Task &t : tasks()) {
      aacher_descriptor d{};
      d.id = t.id;
      d.version = "0.1.0";
      d.description = t.description;
      d.params = params(t);
      d.param_count = t.has_object ? 6 : 4;
      reg.add_env(d, [&t](const aacher_host *, const sdk::Settings &s) { return std::make_unique<FetchEnv>(t, s); });
    }
    return reg;
  }();
  return r;
}

}  // namespace
}  // namespace aacher::bullet_fetch

AACHER_DEFINE_PLUGIN(aacher::bullet_fetch::registry)
