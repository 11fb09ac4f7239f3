// Gymnasium-Robotics' Fetch tasks on their own MuJoCo models, stepped as its fetch_env.py (MujocoFetchEnv) steps
// them: a reference to hold the Bullet tasks against, behind the same env ABI, built against the SDK alone.
// The models are not part of this project: the `assets` setting names the folder holding Gymnasium-Robotics'
// reach.xml, push.xml, slide.xml and pick_and_place.xml (gymnasium_robotics/envs/assets/fetch); its default is
// $AACHER_GYMNASIUM_FETCH.
#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "aacher/fetch_observation.hpp"
#include "aacher/plugin.hpp"

namespace {
using namespace aacher;

constexpr int kSubsteps = 20;          // n_substeps
constexpr uint32_t kMaxSteps = 50;     // the registered time limit
constexpr double kMaxDisplacement = 0.05;  // pos_ctrl *= 0.05
constexpr double kDownQuat[4] = {1, 0, 1, 0};  // rot_ctrl, added to the gripper's quaternion every step

struct Task {
  const char *id, *description, *xml;
  bool has_object, block_gripper, target_in_the_air;
  double base_x;            // initial_qpos robot0:slide0
  double object_qpos[7];    // initial_qpos object0:joint
  double extra_height;      // gripper_extra_height
  double obj_range, target_range;
  double target_offset[3];
};

// The constructor arguments of Gymnasium-Robotics' Mujoco{Reach,Push,Slide,PickAndPlace} classes.
const std::array<Task, 4> kTasks = {{
    {"MujocoFetchReach", "Gymnasium-Robotics FetchReach on its own MuJoCo model", "reach.xml", false, true, true,
     0.4049, {}, 0.2, 0.15, 0.15, {0, 0, 0}},
    {"MujocoFetchPush", "Gymnasium-Robotics FetchPush on its own MuJoCo model", "push.xml", true, true, false, 0.405,
     {1.25, 0.53, 0.4, 1, 0, 0, 0}, 0.0, 0.15, 0.15, {0, 0, 0}},
    {"MujocoFetchSlide", "Gymnasium-Robotics FetchSlide on its own MuJoCo model", "slide.xml", true, true, false,
     0.05, {1.7, 1.1, 0.41, 1, 0, 0, 0}, -0.02, 0.1, 0.3, {0.4, 0, 0}},
    {"MujocoFetchPickAndPlace", "Gymnasium-Robotics FetchPickAndPlace on its own MuJoCo model",
     "pick_and_place.xml", true, false, true, 0.405, {1.25, 0.53, 0.4, 1, 0, 0, 0}, 0.2, 0.15, 0.15, {0, 0, 0}},
}};

double uniform(std::mt19937_64 &rng, double lo, double hi) {
  return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

class Env : public sdk::GoalEnv {
 public:
  Env(const Task &task, const sdk::Settings &s)
      : task_(task),
        spaces_(task.has_object ? sdk::kFetchObservationDim : sdk::kFetchReachObservationDim, 3, 4, 1.0f, kMaxSteps),
        reward_(3, s.get_string("reward_type") == "dense", s.get_float("distance_threshold")) {
    const std::string assets = s.get_string("assets");
    if (assets.empty())
      throw sdk::Error(AACHER_INVALID_ARGUMENT,
                       "setting 'assets' is empty: name the folder with Gymnasium-Robotics' Fetch models "
                       "(gymnasium_robotics/envs/assets/fetch), or set AACHER_GYMNASIUM_FETCH to it");
    path_ = assets + "/" + task.xml;
    load();
    setup();
  }
  ~Env() override {
    mj_deleteData(d_);
    mj_deleteModel(m_);
  }
  Env(const Env &) = delete;
  Env &operator=(const Env &) = delete;

  const aacher_env_spec &spec() const override { return spaces_.spec(); }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<sdk::GoalReward> make_reward() const override {
    return std::make_unique<sdk::DistanceReward>(reward_);
  }

  void reset(uint64_t seed, float *const *obs) override {
    if (!obs || !obs[0] || !obs[1] || !obs[2])
      throw sdk::Error(AACHER_INVALID_ARGUMENT, "reset: NULL observation buffer");
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    mj_resetData(m_, d_);
    d_->time = time0_;
    std::copy(qpos0_.begin(), qpos0_.end(), d_->qpos);
    std::copy(qvel0_.begin(), qvel0_.end(), d_->qvel);
    if (task_.has_object) {
      double x = grip0_[0], y = grip0_[1];
      while (std::hypot(x - grip0_[0], y - grip0_[1]) < 0.1) {
        x = grip0_[0] + uniform(rng_, -task_.obj_range, task_.obj_range);
        y = grip0_[1] + uniform(rng_, -task_.obj_range, task_.obj_range);
      }
      d_->qpos[object_q_] = x;
      d_->qpos[object_q_ + 1] = y;
    }
    mj_forward(m_, d_);
    sample_goal();
    steps_ = 0;
    done_ = false;
    write_obs(obs);
  }

  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    if (done_) throw sdk::Error(AACHER_ERROR, "step after the episode was truncated: call reset first");
    if (!obs || !obs[0] || !obs[1] || !obs[2])
      throw sdk::Error(AACHER_INVALID_ARGUMENT, "step: NULL observation buffer");
    double a[4];
    for (int k = 0; k < 4; ++k) a[k] = std::isfinite(action[k]) ? std::clamp(double(action[k]), -1.0, 1.0) : 0.0;
    if (task_.block_gripper) a[3] = 0;
    // ctrl_set_action: a position actuator's target is its joint's position plus the action.
    for (int i = 0; i < m_->nu; ++i) d_->ctrl[i] = d_->qpos[m_->jnt_qposadr[m_->actuator_trnid[2 * i]]] + a[3];
    // mocap_set_action: the mocap is put on the gripper, then moved by the action.
    for (int k = 0; k < 3; ++k) d_->mocap_pos[k] = d_->xpos[3 * gripper_body_ + k] + kMaxDisplacement * a[k];
    for (int k = 0; k < 4; ++k) d_->mocap_quat[k] = d_->xquat[4 * gripper_body_ + k] + kDownQuat[k];
    for (int k = 0; k < kSubsteps; ++k) mj_step(m_, d_);
    if (task_.block_gripper) {  // _step_callback
      d_->qpos[finger_q_[0]] = 0;
      d_->qpos[finger_q_[1]] = 0;
      mj_forward(m_, d_);
    }
    ++steps_;
    write_obs(obs);
    r.reward = reward_.reward(obs[1], obs[2]);
    r.success = reward_.success(obs[1], obs[2]) ? 1 : 0;
    r.terminated = 0;
    r.truncated = steps_ >= kMaxSteps ? 1 : 0;
    r.info = nullptr;
    done_ = r.truncated != 0;
  }

 private:
  void load() {
    static std::mutex parser;  // MuJoCo's XML compiler is not documented as thread-safe
    std::lock_guard<std::mutex> lock(parser);
    char err[1000] = "";
    m_ = mj_loadXML(path_.c_str(), nullptr, err, sizeof err);
    if (!m_) throw sdk::Error(AACHER_IO_ERROR, "setting 'assets': " + path_ + ": " + err);
    d_ = mj_makeData(m_);
    if (!d_) throw sdk::Error(AACHER_ERROR, path_ + ": MuJoCo could not allocate its data");
  }

  int find(int type, const char *name) const {
    const int i = mj_name2id(m_, type, name);
    if (i < 0) throw sdk::Error(AACHER_INVALID_ARGUMENT, path_ + ": the model has no '" + name + "'");
    return i;
  }
  int joint_qpos(const char *name) const { return m_->jnt_qposadr[find(mjOBJ_JOINT, name)]; }

  // _env_setup and _initialize_simulation: the start state every episode is reset to.
  void setup() {
    if (m_->nmocap != 1) throw sdk::Error(AACHER_INVALID_ARGUMENT, path_ + ": expected one mocap body");
    d_->qpos[joint_qpos("robot0:slide0")] = task_.base_x;
    d_->qpos[joint_qpos("robot0:slide1")] = 0.48;
    d_->qpos[joint_qpos("robot0:slide2")] = 0.0;
    if (task_.has_object) {
      object_q_ = joint_qpos("object0:joint");
      std::copy(task_.object_qpos, task_.object_qpos + 7, d_->qpos + object_q_);
      object_site_ = find(mjOBJ_SITE, "object0");
    }
    for (int i = 0; i < m_->neq; ++i)  // reset_mocap_welds
      if (m_->eq_type[i] == mjEQ_WELD) {
        const double pose[7] = {0, 0, 0, 0, 0, 0, 1};
        std::copy(pose, pose + 7, m_->eq_data + i * mjNEQDATA);
      }
    mj_forward(m_, d_);
    grip_site_ = find(mjOBJ_SITE, "robot0:grip");
    gripper_body_ = find(mjOBJ_BODY, "robot0:gripper_link");
    const char *fingers[2] = {"robot0:r_gripper_finger_joint", "robot0:l_gripper_finger_joint"};
    for (int k = 0; k < 2; ++k) {
      const int j = find(mjOBJ_JOINT, fingers[k]);
      finger_q_[k] = m_->jnt_qposadr[j];
      finger_v_[k] = m_->jnt_dofadr[j];
    }
    const double offset[3] = {-0.498, 0.005, -0.431 + task_.extra_height};
    for (int k = 0; k < 3; ++k) d_->mocap_pos[k] = offset[k] + d_->site_xpos[3 * grip_site_ + k];
    std::copy(kDownQuat, kDownQuat + 4, d_->mocap_quat);
    for (int k = 0; k < 10 * kSubsteps; ++k) mj_step(m_, d_);
    std::copy(d_->site_xpos + 3 * grip_site_, d_->site_xpos + 3 * grip_site_ + 3, grip0_);
    if (task_.has_object) height_offset_ = d_->site_xpos[3 * object_site_ + 2];
    qpos0_.assign(d_->qpos, d_->qpos + m_->nq);
    qvel0_.assign(d_->qvel, d_->qvel + m_->nv);
    time0_ = d_->time;
  }

  void sample_goal() {
    const double tr = task_.target_range;
    for (int k = 0; k < 3; ++k) goal_[k] = grip0_[k] + uniform(rng_, -tr, tr);
    if (task_.has_object) {
      for (int k = 0; k < 3; ++k) goal_[k] += task_.target_offset[k];
      goal_[2] = height_offset_;
      if (task_.target_in_the_air && uniform(rng_, 0, 1) < 0.5) goal_[2] += uniform(rng_, 0, 0.45);
    }
  }

  // The site's world linear and angular velocity (get_site_xvelp / xvelr).
  void site_velocity(int site, double *lin, double *ang) const {
    double v[6];
    mj_objectVelocity(m_, d_, mjOBJ_SITE, site, v, 0);
    std::copy(v, v + 3, ang);
    std::copy(v + 3, v + 6, lin);
  }

  // Gymnasium-Robotics' layout (aacher/fetch_observation.hpp) from the sites and joints it reads.
  void write_obs(float *const *obs) const {
    sdk::FetchState s;
    double grip_w[3];
    std::copy(d_->site_xpos + 3 * grip_site_, d_->site_xpos + 3 * grip_site_ + 3, s.grip_pos);
    site_velocity(grip_site_, s.grip_velp, grip_w);
    for (int k = 0; k < 2; ++k) {
      s.finger_q[k] = d_->qpos[finger_q_[k]];
      s.finger_qd[k] = d_->qvel[finger_v_[k]];
    }
    if (task_.has_object) {
      std::copy(d_->site_xpos + 3 * object_site_, d_->site_xpos + 3 * object_site_ + 3, s.object_pos);
      std::copy(d_->site_xmat + 9 * object_site_, d_->site_xmat + 9 * object_site_ + 9, s.object_rot);
      site_velocity(object_site_, s.object_velp, s.object_velr);
    }
    sdk::write_fetch_observation(s, task_.has_object, kSubsteps * 0.002, obs[0], obs[1]);
    for (int k = 0; k < 3; ++k) obs[2][k] = static_cast<float>(goal_[k]);
  }

  const Task &task_;
  sdk::GoalSpaces spaces_;  // observation 25 (10 without an object), goals 3, action 4 in [-1, 1]
  sdk::DistanceReward reward_;  // shared by step() and the detached reward
  std::string path_;
  mjModel *m_ = nullptr;
  mjData *d_ = nullptr;
  int grip_site_ = 0, object_site_ = 0, gripper_body_ = 0, object_q_ = 0;
  int finger_q_[2] = {0, 0}, finger_v_[2] = {0, 0};  // right, left: the order of robot_get_obs
  double grip0_[3] = {0, 0, 0}, height_offset_ = 0, time0_ = 0, goal_[3] = {0, 0, 0};
  std::vector<double> qpos0_, qvel0_;
  std::mt19937_64 rng_{0};
  uint32_t steps_ = 0;
  bool done_ = true;
};

const char *const kRewardTypes[] = {"sparse", "dense"};

// The default `assets`: $AACHER_GYMNASIUM_FETCH when the plugin is loaded, else "" (every instance refused).
const char *default_assets() {
  static const std::string folder = [] {
    const char *env = std::getenv("AACHER_GYMNASIUM_FETCH");
    return std::string(env ? env : "");
  }();
  return folder.c_str();
}

const aacher_param *params() {
  static const aacher_param p[] = {
      sdk::param_string("assets", default_assets(), nullptr, 0,
                        "the folder with Gymnasium-Robotics' Fetch models (gymnasium_robotics/envs/assets/fetch); "
                        "default: $AACHER_GYMNASIUM_FETCH"),
      sdk::param_string("reward_type", "sparse", kRewardTypes, 2,
                        "sparse: -(d > distance_threshold); dense: -d (d in metres)"),
      sdk::param_float("distance_threshold", 0.05, 1e-4, 1.0, "goal distance counted as success, metres"),
  };
  return p;
}

const sdk::Registry &registry() {
  static const sdk::Registry r = [] {
    sdk::Registry reg;
    for (const Task &t : kTasks) {
      aacher_descriptor d{};
      d.id = t.id;
      d.version = "0.1.0";
      d.description = t.description;
      d.params = params();
      d.param_count = 3;
      reg.add_env(d, [&t](const aacher_host *, const sdk::Settings &s) { return std::make_unique<Env>(t, s); });
    }
    return reg;
  }();
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
