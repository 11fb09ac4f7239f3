// Test fixture: a well-behaved C++ plugin (aacher::sdk) with a tiny 2-D goal env "TestGoal" and a trivial agent
// "TestAgent". Two settings exist only to prove failures cross the boundary as status + message.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <stdexcept>

#include "aacher/plugin.hpp"

namespace {

using namespace aacher::sdk;

constexpr uint32_t kDim = 2;

struct TestReward : GoalReward {
  double threshold;
  bool dense;
  TestReward(double t, bool d) : threshold(t), dense(d) {}
  uint32_t goal_dim() const override { return kDim; }
  static float dist(const float *a, const float *d) { return std::hypot(a[0] - d[0], a[1] - d[1]); }
  void compute_reward(uint32_t n, const float *a, const float *d, float *r) const override {
    for (uint32_t k = 0; k < n; ++k) {
      const float x = dist(a + k * kDim, d + k * kDim);
      r[k] = dense ? -x : -(x > threshold ? 1.f : 0.f);
    }
  }
  void is_success(uint32_t n, const float *a, const float *d, float *s) const override {
    for (uint32_t k = 0; k < n; ++k) s[k] = dist(a + k * kDim, d + k * kDim) < threshold ? 1.f : 0.f;
  }
};

class TestGoal : public GoalEnv {
 public:
  explicit TestGoal(const Settings &s)
      : reward_(s.get_float("threshold"), s.get_string("reward_type") == "dense"),
        fail_reset_(s.get_bool("fail_reset")) {
    if (s.get_bool("fail_create")) throw std::invalid_argument("TestGoal: create failed on purpose (fail_create: true)");
    start_ = s.get_list("start");
    if (start_.size() != kDim) throw std::invalid_argument("TestGoal: 'start' needs 2 values");
    obs_specs_[0] = {"observation", AACHER_DTYPE_F32, 1, {4}, nullptr, nullptr};
    obs_specs_[1] = {"achieved_goal", AACHER_DTYPE_F32, 1, {kDim}, nullptr, nullptr};
    obs_specs_[2] = {"desired_goal", AACHER_DTYPE_F32, 1, {kDim}, nullptr, nullptr};
    spec_.observation_count = 3;
    spec_.observations = obs_specs_;
    spec_.action = {"action", AACHER_DTYPE_F32, 1, {kDim}, low_, high_};
    spec_.max_episode_steps = static_cast<uint32_t>(s.get_int("max_steps"));
  }
  const aacher_env_spec &spec() const override { return spec_; }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<GoalReward> make_reward() const override { return std::make_unique<TestReward>(reward_); }

  void reset(uint64_t seed, float *const *obs) override {
    if (fail_reset_) throw std::runtime_error("TestGoal: reset failed on purpose (fail_reset: true)");
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    std::uniform_real_distribution<float> u(-1.f, 1.f);
    pos_[0] = static_cast<float>(start_[0]);
    pos_[1] = static_cast<float>(start_[1]);
    goal_[0] = u(rng_);
    goal_[1] = u(rng_);
    t_ = 0;
    ended_ = false;
    write(obs);
  }
  void step(const float *action, float *const *obs, aacher_step_result &r) override {
    if (ended_) throw Error(AACHER_INVALID_ARGUMENT, "TestGoal: step after the episode ended; call reset");
    for (uint32_t k = 0; k < kDim; ++k) pos_[k] += 0.1f * std::fmax(-1.f, std::fmin(1.f, action[k]));
    ++t_;
    write(obs);
    float rew = 0, suc = 0;
    reward_.compute_reward(1, pos_, goal_, &rew);
    reward_.is_success(1, pos_, goal_, &suc);
    r.reward = rew;
    r.success = suc != 0.f;
    r.truncated = t_ >= spec_.max_episode_steps;
    ended_ = r.truncated;
  }

 private:
  void write(float *const *obs) {
    obs[0][0] = pos_[0];
    obs[0][1] = pos_[1];
    obs[0][2] = goal_[0] - pos_[0];
    obs[0][3] = goal_[1] - pos_[1];
    for (uint32_t k = 0; k < kDim; ++k) obs[1][k] = pos_[k], obs[2][k] = goal_[k];
  }
  TestReward reward_;
  bool fail_reset_;
  std::vector<double> start_;
  aacher_tensor_spec obs_specs_[3];
  aacher_env_spec spec_{};
  float low_[kDim] = {-1.f, -1.f}, high_[kDim] = {1.f, 1.f};
  std::mt19937_64 rng_{0};
  float pos_[kDim] = {0, 0}, goal_[kDim] = {0, 0};
  uint32_t t_ = 0;
  bool ended_ = true;
};

// Acts with zeros; stores nothing but a count. Enough for schema and lifecycle tests, not for learning.
class TestAgent : public Agent {
 public:
  explicit TestAgent(const Settings &s) : actors_(s.get_int("actors")) {}
  void setup(const aacher_agent_setup &s) override { action_dim_ = s.action_dim; }
  void act(uint32_t n, const float *, const float *, bool, float *action, float *q) override {
    for (uint32_t k = 0; k < n * action_dim_; ++k) action[k] = 0.f;
    if (q)
      for (uint32_t k = 0; k < n; ++k) q[k] = 0.f;
  }
  void store_episodes(uint32_t n, const aacher_episode *) override { stored_ += n; }
  void train(uint32_t) override {}
  void update_targets() override {}
  std::vector<std::pair<std::string, double>> metrics() override {
    return {{"test/stored", static_cast<double>(stored_)}, {"test/actors", static_cast<double>(actors_)}};
  }
  void save(const std::string &path, uint32_t) override {
    std::ofstream(path) << "TestAgent " << stored_ << "\n";
  }
  void load(const std::string &path) override {
    std::ifstream in(path);
    std::string tag;
    if (!(in >> tag >> stored_) || tag != "TestAgent") throw Error(AACHER_IO_ERROR, "TestAgent: not a TestAgent file: " + path);
  }

 private:
  int64_t actors_;
  uint32_t action_dim_ = 0;
  uint64_t stored_ = 0;
};

const char *const kRewardTypes[] = {"sparse", "dense"};
const double kStart[] = {0.0, 0.0};

const Registry &registry() {
  static const Registry r = [] {
    static const aacher_param env_params[] = {
        param_int("max_steps", 20, 1, 1000, "steps per episode"),
        param_float("threshold", 0.05, 0.0, 1.0, "success distance (m)"),
        param_string("reward_type", "sparse", kRewardTypes, 2, "sparse: -(d > threshold); dense: -d"),
        param_list("start", kStart, 2, -1.0, 1.0, "start position (m)"),
        param_bool("fail_reset", false, "test only: reset() throws"),
        param_bool("fail_create", false, "test only: create() throws"),
    };
    static const aacher_param agent_params[] = {
        param_int("actors", 1, 1, 64, "actors in the ensemble"),
        param_float("lr", 0.001, 0.0, 1.0, "learning rate"),
        param_string("note", "none", nullptr, 0, "free text"),
    };
    Registry reg;
    reg.add_env({"TestGoal", nullptr, nullptr, "1.2.3", "test fixture: a 2-D point that must reach a goal", env_params,
                 6, 0},
                [](const aacher_host *, const Settings &s) { return std::make_unique<TestGoal>(s); });
    reg.add_agent({"TestAgent", nullptr, nullptr, "0.1.0", "test fixture: acts with zeros", agent_params, 3, 0},
                  [](const aacher_host *, const Settings &s) { return std::make_unique<TestAgent>(s); });
    return reg;
  }();
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
