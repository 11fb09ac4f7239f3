// Small plugins for the experiment-loop tests (built with aacher_add_plugin, kept out of <build>/plugins):
//   ExpPoint   a goal env: a point in the plane moved by the action towards a goal; seeded, sparse reward
//   ExpPlain   the same point without the goal extension (the host must refuse it)
//              Settings make it fail, end episodes by a fault, block a step until interrupted
//              (AACHER_INTERRUPT_EXTENSION), or take its time in destroy(), as a hardware env may.
//   ExpLinear  a tiny learning agent: it fits a linear model D of the goal displacement per action (SGD on
//              transitions drawn from its replay with its own RNG) and acts with a = clip(k D^T (g - ag)) plus
//              Gaussian noise when exploring. Its whole state (D, RNG, loss sums, replay) is saved and loaded,
//              so save/load/resume are exercised for real. It takes terminal flags and counts them. With
//              `snapshot` it offers the policy snapshot extension (its own noise stream) and counts the snapshot
//              acts that ran while train() did.
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "aacher/plugin.hpp"

namespace {

using aacher::sdk::Error;

double unit(std::mt19937_64 &rng) { return double(rng() >> 11) * 0x1.0p-53; }  // [0, 1), portable

// ---------------------------------------------------------------------------------------------------------
// ExpPoint

constexpr uint32_t kDim = 2;
constexpr float kReach = 0.15f;  // success radius
constexpr float kStep = 0.2f;    // displacement per unit action

float distance(const float *a, const float *b, uint32_t n) {
  float s = 0;
  for (uint32_t k = 0; k < n; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(s);
}

struct PointReward : aacher::sdk::GoalReward {
  uint32_t goal_dim() const override { return kDim; }
  void compute_reward(uint32_t n, const float *a, const float *d, float *r) const override {
    for (uint32_t k = 0; k < n; ++k) r[k] = distance(a + k * kDim, d + k * kDim, kDim) <= kReach ? 0.0f : -1.0f;
  }
  void is_success(uint32_t n, const float *a, const float *d, float *s) const override {
    for (uint32_t k = 0; k < n; ++k) s[k] = distance(a + k * kDim, d + k * kDim, kDim) <= kReach ? 1.0f : 0.0f;
  }
};

class Point : public aacher::sdk::GoalEnv {
 public:
  Point(const aacher::sdk::Settings &s)
      : terminate_(s.get_bool("terminate_at_success")), delay_us_(s.get_int("step_delay_us")),
        spin_us_(s.get_int("step_spin_us")), fail_from_(s.get_int("fail_resets_from")),
        fail_count_(s.get_int("fail_resets")), fail_step_(s.get_int("fail_step")),
        fault_from_(s.get_int("fault_from_step")), block_step_(s.get_int("block_step")),
        destroy_delay_ms_(s.get_int("destroy_delay_ms")), destroy_log_(s.get_string("destroy_log")) {
    specs_[0] = {"observation", AACHER_DTYPE_F32, 1, {kDim}, nullptr, nullptr};
    specs_[1] = {"achieved_goal", AACHER_DTYPE_F32, 1, {kDim}, nullptr, nullptr};
    specs_[2] = {"desired_goal", AACHER_DTYPE_F32, 1, {kDim}, nullptr, nullptr};
    spec_.observation_count = 3;
    spec_.observations = specs_;
    spec_.action = {"action", AACHER_DTYPE_F32, 1, {kDim}, low_, high_};
    spec_.max_episode_steps = static_cast<uint32_t>(s.get_int("max_steps"));
  }
  ~Point() override {
    if (destroy_delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(destroy_delay_ms_));
    if (!destroy_log_.empty()) std::ofstream(destroy_log_, std::ios::app) << "destroyed\n";
  }
  const aacher_env_spec &spec() const override { return spec_; }
  Indices goal_indices() const override { return {0, 1, 2}; }
  std::unique_ptr<aacher::sdk::GoalReward> make_reward() const override { return std::make_unique<PointReward>(); }
  bool interruptible() const override { return true; }
  void interrupt() override {
    std::lock_guard<std::mutex> lock(mutex_);
    interrupted_ = true;
    wake_.notify_all();
  }

  void reset(uint64_t seed, float *const *obs) override {
    const int64_t r = resets_++;
    if (fail_from_ >= 0 && r >= fail_from_ && (fail_count_ < 0 || r < fail_from_ + fail_count_))
      throw Error(AACHER_IO_ERROR, "reset " + std::to_string(r) + " refused (fail_resets_from)");
    if (seed != AACHER_SEED_NONE) rng_.seed(seed);
    for (uint32_t k = 0; k < kDim; ++k) {
      p_[k] = float(2 * unit(rng_) - 1);
      g_[k] = float(2 * unit(rng_) - 1);
    }
    t_ = 0;
    done_ = false;
    write(obs);
  }
  void step(const float *a, float *const *obs, aacher_step_result &r) override {
    if (done_) throw Error(AACHER_INVALID_ARGUMENT, "step after the episode ended");
    if (++steps_ == fail_step_) throw Error(AACHER_IO_ERROR, "step " + std::to_string(steps_) + " failed (fail_step)");
    if (steps_ == block_step_) {  // a step that waits for a robot that never answers
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::seconds(60), [&] { return interrupted_; });
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (interrupted_) throw Error(AACHER_IO_ERROR, "step " + std::to_string(steps_) + ": interrupted");
    }
    if (delay_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(delay_us_));
    if (spin_us_ > 0) {  // CPU work standing in for a physics step
      const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(spin_us_);
      while (std::chrono::steady_clock::now() < until) {
      }
    }
    for (uint32_t k = 0; k < kDim; ++k) p_[k] = std::clamp(p_[k] + kStep * std::clamp(a[k], -1.0f, 1.0f), -1.5f, 1.5f);
    ++t_;
    const bool success = distance(p_, g_, kDim) <= kReach;
    r.reward = success ? 0.0 : -1.0;
    r.success = success;
    r.terminated = terminate_ && success;
    r.truncated = !r.terminated && t_ >= spec_.max_episode_steps;
    if (fault_from_ >= 0 && steps_ >= fault_from_) {  // a protective stop that persists
      r.terminated = 0;
      r.truncated = 1;
      r.info = "{\"reason\": \"protective stop (fault_from_step)\"}";
    }
    done_ = r.terminated || r.truncated;
    write(obs);
  }

 private:
  void write(float *const *obs) const {
    for (uint32_t k = 0; k < kDim; ++k) obs[0][k] = obs[1][k] = p_[k], obs[2][k] = g_[k];
  }
  bool terminate_;
  int64_t delay_us_, spin_us_, fail_from_, fail_count_, fail_step_, fault_from_, block_step_, destroy_delay_ms_;
  std::string destroy_log_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool interrupted_ = false;
  int64_t resets_ = 0, steps_ = 0;
  float low_[kDim] = {-1, -1}, high_[kDim] = {1, 1};
  aacher_tensor_spec specs_[3];
  aacher_env_spec spec_{};
  std::mt19937_64 rng_;
  float p_[kDim] = {}, g_[kDim] = {};
  uint32_t t_ = 0;
  bool done_ = false;
};

// Same dynamics, no goal extension.
class Plain : public aacher::sdk::Env {
 public:
  explicit Plain(const aacher::sdk::Settings &s) : inner_(s) {}
  const aacher_env_spec &spec() const override { return inner_.spec(); }
  void reset(uint64_t seed, float *const *obs) override { inner_.reset(seed, obs); }
  void step(const float *a, float *const *obs, aacher_step_result &r) override { inner_.step(a, obs, r); }

 private:
  Point inner_;
};

// ---------------------------------------------------------------------------------------------------------
// ExpLinear

class Linear : public aacher::sdk::Agent {
 public:
  Linear(const aacher::sdk::Settings &s)
      : noise_(s.get_float("noise")), lr_(s.get_float("lr")), batch_(s.get_int("batch")),
        train_sleep_us_(s.get_int("train_sleep_us")), snapshot_(s.get_bool("snapshot")) {}

  void setup(const aacher_agent_setup &s) override {
    O_ = s.obs_dim, G_ = s.goal_dim, A_ = s.action_dim, T_ = s.max_episode_steps;
    if (O_ < G_) throw Error(AACHER_INVALID_ARGUMENT, "ExpLinear needs the achieved goal at the start of obs");
    low_.assign(s.action_low, s.action_low + A_);
    high_.assign(s.action_high, s.action_high + A_);
    env_id_ = s.env_id ? s.env_id : "";
    rng_.seed(s.seed);
    snap_rng_.seed(s.seed ^ 0x5eedu);
    D_.assign(size_t(G_) * A_, 0.0f);
  }

  void act(uint32_t n, const float *obs, const float *goal, bool explore, float *action, float *q) override {
    act_with(D_, rng_, n, obs, goal, explore, action, q);
  }

  bool has_policy_snapshot() const override { return snapshot_; }
  void take_policy_snapshot() override {
    snap_D_ = D_;
    snap_taken_ = true;
  }
  void act_with_snapshot(uint32_t n, const float *obs, const float *goal, bool explore, float *action) override {
    if (!snap_taken_) throw Error(AACHER_ERROR, "act with the snapshot before take()");
    if (in_train_.load()) ++acts_beside_train_;
    act_with(snap_D_, snap_rng_, n, obs, goal, explore, action, nullptr);
  }

  void act_with(const std::vector<float> &D, std::mt19937_64 &rng, uint32_t n, const float *obs, const float *goal,
                bool explore, float *action, float *q) {
    for (uint32_t i = 0; i < n; ++i) {
      const float *ag = obs + size_t(i) * O_;
      const float *g = goal + size_t(i) * G_;
      float *a = action + size_t(i) * A_;
      for (uint32_t j = 0; j < A_; ++j) {
        float v = 0;
        for (uint32_t k = 0; k < G_; ++k) v += D[k * A_ + j] * (g[k] - ag[k]);
        v *= 25.0f;
        if (explore) v += float(noise_ * gauss(rng));
        a[j] = std::clamp(v, low_[j], high_[j]);
      }
      if (q) {  // minus the distance left after the predicted move
        float s = 0;
        for (uint32_t k = 0; k < G_; ++k) {
          float moved = ag[k];
          for (uint32_t j = 0; j < A_; ++j) moved += D[k * A_ + j] * a[j];
          s += (g[k] - moved) * (g[k] - moved);
        }
        q[i] = -std::sqrt(s);
      }
    }
  }

  bool takes_terminal() const override { return true; }
  void store_terminal_episodes(uint32_t n, const aacher_episode *eps, const int32_t *terminated) override {
    for (uint32_t e = 0; e < n; ++e) terminal_episodes_ += terminated[e] ? 1 : 0;
    store_episodes(n, eps);
  }

  void store_episodes(uint32_t n, const aacher_episode *eps) override {
    for (uint32_t e = 0; e < n; ++e) {
      const aacher_episode &ep = eps[e];
      if (ep.steps == 0 || ep.steps > T_) throw Error(AACHER_INVALID_ARGUMENT, "episode of " + std::to_string(ep.steps) + " steps");
      for (uint32_t t = 0; t < ep.steps; ++t) {
        for (uint32_t k = 0; k < G_; ++k) replay_.push_back(ep.achieved_goal[size_t(t) * G_ + k]);
        for (uint32_t j = 0; j < A_; ++j) replay_.push_back(ep.actions[size_t(t) * A_ + j]);
        for (uint32_t k = 0; k < G_; ++k) replay_.push_back(ep.achieved_goal[size_t(t + 1) * G_ + k]);
        // desired goals are read too, so a wrong layout would show up as garbage (ASan) in the tests
        for (uint32_t k = 0; k < G_; ++k) (void)ep.desired_goal[size_t(t) * G_ + k];
      }
    }
  }

  void train(uint32_t batches) override {
    in_train_.store(true);
    train_batches(batches);
    in_train_.store(false);
  }

  void train_batches(uint32_t batches) {
    const size_t row = 2 * G_ + A_, count = replay_.size() / row;
    if (count == 0) return;
    for (uint32_t b = 0; b < batches; ++b) {
      if (train_sleep_us_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(train_sleep_us_));
      std::vector<float> grad(D_.size(), 0.0f);
      double loss = 0;
      for (int64_t s = 0; s < batch_; ++s) {
        const float *tr = &replay_[(rng_() % count) * row];
        const float *ag = tr, *u = tr + G_, *next = tr + G_ + A_;
        for (uint32_t k = 0; k < G_; ++k) {
          float pred = 0;
          for (uint32_t j = 0; j < A_; ++j) pred += D_[k * A_ + j] * u[j];
          const float err = pred - (next[k] - ag[k]);
          loss += double(err) * err;
          for (uint32_t j = 0; j < A_; ++j) grad[k * A_ + j] += err * u[j];
        }
      }
      for (size_t k = 0; k < D_.size(); ++k) D_[k] -= float(lr_ / double(batch_)) * grad[k];
      loss_sum_ += loss / double(batch_);
      ++loss_n_;
    }
  }

  void update_targets() override { ++target_updates_; }

  std::vector<std::pair<std::string, double>> metrics() override {
    std::vector<std::pair<std::string, double>> m = {
        {"train/loss", loss_n_ ? loss_sum_ / double(loss_n_) : 0.0},
        {"stats/d00", D_.empty() ? 0.0 : D_[0]},
        {"buffer/transitions", double(replay_.size() / (2 * G_ + A_))},
        {"stats/target_updates", double(target_updates_)},
        {"stats/terminal_episodes", double(terminal_episodes_)}};
    if (snapshot_) m.push_back({"stats/acts_beside_train", double(acts_beside_train_)});
    loss_sum_ = 0;
    loss_n_ = 0;
    return m;
  }

  void save(const std::string &path, uint32_t flags) override {
    std::ostringstream o;
    o << "exp-linear 1\nenv " << env_id_ << "\ndims " << O_ << ' ' << G_ << ' ' << A_ << ' ' << T_ << "\nrng " << rng_
      << "\nsrng " << snap_rng_ << "\nstate " << hex(loss_sum_) << ' ' << loss_n_ << ' ' << target_updates_ << "\nD";
    for (float d : D_) o << ' ' << hex(d);
    const bool with_replay = flags & AACHER_SAVE_REPLAY;
    o << "\nreplay " << (with_replay ? replay_.size() : 0) << '\n';
    if (with_replay)
      for (float v : replay_) o << hex(v) << '\n';
    std::string body = o.str();
    body += "checksum " + std::to_string(checksum(body)) + "\n";
    const std::string tmp = path + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f << body;
      if (!f) throw Error(AACHER_IO_ERROR, "cannot write '" + tmp + "'");
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) throw Error(AACHER_IO_ERROR, "cannot rename '" + tmp + "'");
  }

  void load(const std::string &path) override {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw Error(AACHER_IO_ERROR, "cannot read '" + path + "'");
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string text = ss.str();
    const size_t at = text.rfind("checksum ");
    if (at == std::string::npos || text.back() != '\n') throw Error(AACHER_IO_ERROR, "'" + path + "' is truncated");
    if (std::to_string(checksum(text.substr(0, at))) + "\n" != text.substr(at + 9))
      throw Error(AACHER_IO_ERROR, "'" + path + "' is corrupted (checksum mismatch)");
    std::istringstream in(text.substr(0, at));
    std::string word, env;
    uint32_t O, G, A, T;
    in >> word >> word;
    in >> word >> env;
    if (env != env_id_) throw Error(AACHER_INVALID_ARGUMENT, "'" + path + "' is for env '" + env + "'");
    in >> word >> O >> G >> A >> T;
    if (O != O_ || G != G_ || A != A_ || T != T_) throw Error(AACHER_INVALID_ARGUMENT, "'" + path + "' has other shapes");
    std::mt19937_64 rng, snap_rng;
    std::string hs;
    in >> word >> rng >> word >> snap_rng >> word >> hs;
    double loss_sum = std::strtod(hs.c_str(), nullptr);
    int64_t loss_n, updates;
    in >> loss_n >> updates >> word;
    std::vector<float> D(D_.size());
    for (float &d : D) in >> hs, d = std::strtof(hs.c_str(), nullptr);
    size_t n;
    in >> word >> n;
    std::vector<float> replay(n);
    for (float &v : replay) in >> hs, v = std::strtof(hs.c_str(), nullptr);
    if (!in) throw Error(AACHER_IO_ERROR, "'" + path + "' is malformed");
    rng_ = rng, snap_rng_ = snap_rng, loss_sum_ = loss_sum, loss_n_ = loss_n, target_updates_ = updates, D_ = D, replay_ = replay;
  }

 private:
  static std::string hex(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%a", v);
    return b;
  }
  static uint64_t checksum(const std::string &s) {
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
  }
  static double gauss(std::mt19937_64 &rng) {  // Box-Muller on the portable uniform
    const double u1 = 1.0 - unit(rng), u2 = unit(rng);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

  double noise_, lr_;
  int64_t batch_, train_sleep_us_;
  bool snapshot_;
  uint32_t O_ = 0, G_ = 0, A_ = 0, T_ = 0;
  std::vector<float> low_, high_, D_, replay_;
  std::string env_id_;
  std::mt19937_64 rng_;
  // The snapshot: its copy of D and its own noise stream (train() draws from rng_ meanwhile).
  std::vector<float> snap_D_;
  std::mt19937_64 snap_rng_;
  bool snap_taken_ = false;
  std::atomic<bool> in_train_{false};
  int64_t acts_beside_train_ = 0;
  double loss_sum_ = 0;
  int64_t loss_n_ = 0, target_updates_ = 0;
  int64_t terminal_episodes_ = 0;  // episodes stored with a terminal flag (not saved: a test's counter)
};

const aacher_param kPointParams[] = {
    aacher::sdk::param_int("max_steps", 12, 1, 1000, "episode time limit (steps)"),
    aacher::sdk::param_bool("terminate_at_success", false, "end the episode (terminated) on reaching the goal"),
    aacher::sdk::param_int("step_delay_us", 0, 0, 1000000, "sleep per step, to slow a run down (microseconds)"),
    aacher::sdk::param_int("step_spin_us", 0, 0, 1000000, "busy CPU time per step, for throughput checks (microseconds)"),
    aacher::sdk::param_int("fail_resets_from", -1, -1, 1000000, "this instance's resets fail from this one on (0-based; -1: never)"),
    aacher::sdk::param_int("fail_resets", -1, -1, 1000000, "how many of them fail (-1: all)"),
    aacher::sdk::param_int("fail_step", -1, -1, 1000000, "this instance's step of this number fails (1-based, over its life; -1: never)"),
    aacher::sdk::param_int("fault_from_step", -1, -1, 1000000, "from this step on (1-based, over its life) every step ends the episode by a fault: truncated with a reason (-1: never)"),
    aacher::sdk::param_int("block_step", -1, -1, 1000000, "this step (1-based, over its life) blocks until the env is interrupted, at most 60 s (-1: never)"),
    aacher::sdk::param_int("destroy_delay_ms", 0, 0, 600000, "destroy() sleeps this long, as a slow hardware stop (milliseconds)"),
    aacher::sdk::param_string("destroy_log", "", nullptr, 0, "destroy() appends a line to this file (\"\": none)"),
};
const aacher_param kLinearParams[] = {
    aacher::sdk::param_float("noise", 0.5, 0, 10, "exploration noise std (action units)"),
    aacher::sdk::param_float("lr", 0.5, 0, 10, "SGD step size"),
    aacher::sdk::param_int("batch", 16, 1, 4096, "transitions per training batch"),
    aacher::sdk::param_int("train_sleep_us", 0, 0, 1000000, "sleep per batch, to slow a run down (microseconds)"),
    aacher::sdk::param_bool("snapshot", false, "offer the policy snapshot extension"),
};

const aacher::sdk::Registry &registry() {
  static const aacher::sdk::Registry r = [] {
    aacher::sdk::Registry reg;
    reg.add_env({"ExpPoint", nullptr, nullptr, "1.0.0", "test goal env: a point moved to a goal", kPointParams, std::size(kPointParams), 0},
                [](const aacher_host *, const aacher::sdk::Settings &s) { return std::make_unique<Point>(s); });
    reg.add_env({"ExpPlain", nullptr, nullptr, "1.0.0", "test env without the goal extension", kPointParams, std::size(kPointParams), 0},
                [](const aacher_host *, const aacher::sdk::Settings &s) { return std::make_unique<Plain>(s); });
    reg.add_agent({"ExpLinear", nullptr, nullptr, "1.0.0", "test agent: linear model, tiny state", kLinearParams, std::size(kLinearParams), 0},
                  [](const aacher_host *, const aacher::sdk::Settings &s) { return std::make_unique<Linear>(s); });
    return reg;
  }();
  return r;
}

}  // namespace

AACHER_DEFINE_PLUGIN(registry)
