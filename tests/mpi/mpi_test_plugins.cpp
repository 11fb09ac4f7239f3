// Plugins for the MPI job tests (kept out of <build>/plugins). Both read the worker's rank from the host's
// collective, the way a real plugin would.
//   MpiPoint  a 2-D point moved towards a goal; on rank `fail_rank` its reset number `fail_at_reset` (counted
//             per process) fails with an error (fail_mode: error) or kills the process (fail_mode: kill).
//   MpiDrift  a one-number "agent" that keeps the workers in sync (it broadcasts its start value and every
//             rank applies the same update) until batch `drift_after`, after which rank 1 drifts; with
//             start_synced false the ranks start apart. For the host's sync check.
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <random>

#include "aacher/plugin.hpp"

namespace {

using aacher::sdk::Error;

const aacher_collective *collective_of(const aacher_host *host) {
  return host && host->get_extension
             ? static_cast<const aacher_collective *>(host->get_extension(host, AACHER_COLLECTIVE_EXTENSION))
             : nullptr;
}

constexpr float kReach = 0.1f;

struct Reward : aacher::sdk::GoalReward {
  uint32_t goal_dim() const override { return 2; }
  void compute_reward(uint32_t n, const float *a, const float *d, float *r) const override {
    for (uint32_t k = 0; k < n; ++k) r[k] = std::hypot(a[2 * k] - d[2 * k], a[2 * k + 1] - d[2 * k + 1]) < kReach ? 0.0f : -1.0f;
  }
  void is_success(uint32_t n, const float *a, const float *d, float *s) const override {
    compute_reward(n, a, d, s);
    for (uint32_t k = 0; k < n; ++k) s[k] += 1.0f;
  }
};

std::atomic<int64_t> g_resets{0};

class Point : public aacher::sdk::GoalEnv {
 public:
  Point(const aacher_host *host, const aacher::sdk::Settings &s)
      : fail_at_(s.get_int("fail_at_reset")), kill_(s.get_string("fail_mode") == "kill") {
    const aacher_collective *c = collective_of(host);
    fails_here_ = s.get_int("fail_rank") >= 0 && c && int64_t(c->rank) == s.get_int("fail_rank");
    for (int k = 0; k < 3; ++k) specs_[k] = {kNames[k], AACHER_DTYPE_F32, 1, {2}, nullptr, nullptr};
    spec_.observation_count = 3;
    spec_.observations = specs_;
    spec_.action = {"action", AACHER_DTYPE_F32, 1, {2}, low_, high_};
    spec_.max_episode_steps = uint32_t(s.get_int("max_steps"));
  }
  const aacher_env_spec &spec() const override { return spec_; }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<aacher::sdk::GoalReward> make_reward() const override { return std::make_unique<Reward>(); }

  void reset(uint64_t seed, float *const *obs) override {
    if (fails_here_ && ++g_resets == fail_at_) {
      if (kill_) raise(SIGKILL);
      throw Error(AACHER_ERROR, "injected env failure at reset " + std::to_string(fail_at_));
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> U(-1.0f, 1.0f);
    for (int k = 0; k < 2; ++k) p_[k] = U(rng), g_[k] = U(rng);
    t_ = 0;
    write(obs);
  }
  void step(const float *a, float *const *obs, aacher_step_result &r) override {
    for (int k = 0; k < 2; ++k) p_[k] = std::clamp(p_[k] + 0.2f * std::clamp(a[k], -1.0f, 1.0f), -1.5f, 1.5f);
    ++t_;
    r.success = std::hypot(p_[0] - g_[0], p_[1] - g_[1]) < kReach;
    r.reward = r.success ? 0.0 : -1.0;
    r.terminated = false;
    r.truncated = t_ >= spec_.max_episode_steps;
    write(obs);
  }

 private:
  static constexpr const char *kNames[3] = {"observation", "achieved_goal", "desired_goal"};
  void write(float *const *obs) const {
    for (int k = 0; k < 2; ++k) obs[0][k] = obs[1][k] = p_[k], obs[2][k] = g_[k];
  }
  int64_t fail_at_;
  bool kill_, fails_here_ = false;
  float low_[2] = {-1, -1}, high_[2] = {1, 1};
  aacher_tensor_spec specs_[3];
  aacher_env_spec spec_{};
  float p_[2] = {}, g_[2] = {};
  uint32_t t_ = 0;
};

class Drift : public aacher::sdk::Agent {
 public:
  Drift(const aacher_host *host, const aacher::sdk::Settings &s)
      : coll_(collective_of(host)), drift_after_(s.get_int("drift_after")), synced_(s.get_bool("start_synced")) {}

  void setup(const aacher_agent_setup &s) override {
    A_ = s.action_dim;
    w_ = 0.5 + double(s.seed % 1000) * 1e-6;  // the seed includes the rank
    if (coll_ && synced_ && coll_->broadcast(coll_, &w_, sizeof w_) != AACHER_OK) throw Error(AACHER_ERROR, "broadcast");
  }
  void act(uint32_t n, const float *obs, const float *goal, bool, float *action, float *q) override {
    for (uint32_t b = 0; b < n; ++b) {
      for (uint32_t k = 0; k < A_; ++k)
        action[b * A_ + k] = float(std::tanh(w_ * 10.0 * (goal[b * 2 + k % 2] - obs[b * 2 + k % 2])));
      if (q) q[b] = float(-w_);
    }
  }
  void store_episodes(uint32_t, const aacher_episode *) override {}
  void train(uint32_t batches) override {
    for (uint32_t k = 0; k < batches; ++k) {
      w_ = 0.99 * w_ + 0.01;
      if (++batches_ > drift_after_ && drift_after_ >= 0 && coll_ && coll_->rank == 1) w_ += 1e-3;
    }
  }
  void update_targets() override {}
  std::vector<std::pair<std::string, double>> metrics() override { return {{"train/w", w_}}; }
  void save(const std::string &path, uint32_t) override {
    std::ofstream f(path);
    f.precision(17);
    f << w_ << " " << batches_ << "\n";
    if (!f) throw Error(AACHER_IO_ERROR, "cannot write " + path);
  }
  void load(const std::string &path) override {
    std::ifstream f(path);
    if (!(f >> w_ >> batches_)) throw Error(AACHER_IO_ERROR, "cannot read " + path);
  }

 private:
  const aacher_collective *coll_;
  int64_t drift_after_;
  bool synced_;
  uint32_t A_ = 0;
  double w_ = 0;
  int64_t batches_ = 0;
};

const char *const kModes[] = {"error", "kill"};
const aacher_param kPointParams[] = {
    aacher::sdk::param_int("max_steps", 10, 1, 1000, "episode time limit"),
    aacher::sdk::param_int("fail_rank", -1, -1, 1024, "the rank that fails (-1: none)"),
    aacher::sdk::param_int("fail_at_reset", 1, 1, 1000000000, "which reset of that process fails (1-based)"),
    aacher::sdk::param_string("fail_mode", "error", kModes, 2, "error: reset() fails; kill: SIGKILL the process"),
};
const aacher_param kDriftParams[] = {
    aacher::sdk::param_int("drift_after", -1, -1, 1000000000, "rank 1 drifts after this many batches (-1: never)"),
    aacher::sdk::param_bool("start_synced", true, "broadcast rank 0's start value in setup"),
};

const aacher::sdk::Registry &registry() {
  static const aacher::sdk::Registry r = [] {
    aacher::sdk::Registry reg;
    reg.add_env({"MpiPoint", nullptr, nullptr, "1.0.0", "test: 2-D point with injected failures", kPointParams, 4, 0},
                [](const aacher_host *h, const aacher::sdk::Settings &s) { return std::make_unique<Point>(h, s); });
    reg.add_agent({"MpiDrift", nullptr, nullptr, "1.0.0", "test: one-number agent that can drift", kDriftParams, 2, 0},
                  [](const aacher_host *h, const aacher::sdk::Settings &s) { return std::make_unique<Drift>(h, s); });
    return reg;
  }();
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
