// Updates per second of the learning core: one update = one HER batch sampled, critic + actor gradients,
// both Adam steps. Push-sized inputs (obs 25, goal 3, action 4), batch 256, 3 x 256 hidden with LayerNorm;
// members = D = P (A1C1, A10C10, A20C20), threads 1 and 2. BM_Gemm256 is DESIGN.md's yardstick, measured in
// the same run. On a shared machine run it with repetitions and read the _min rows:
//   bench_update --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "aacher/learning/learner.hpp"

using namespace aacher::learning;

namespace {

constexpr uint32_t kObs = 25, kGoal = 3, kAction = 4, kT = 50;

aacher_status reward_fn(const aacher_goal_reward *, uint32_t n, const float *a, const float *d, float *r) {
  for (uint32_t k = 0; k < n; ++k) {
    float s = 0.0f;
    for (uint32_t i = 0; i < kGoal; ++i) s += (a[k * kGoal + i] - d[k * kGoal + i]) * (a[k * kGoal + i] - d[k * kGoal + i]);
    r[k] = std::sqrt(s) > 0.05f ? -1.0f : 0.0f;
  }
  return AACHER_OK;
}

// Multiply-adds of one update per sample: actors forward on o and (target) o2 and backward (weight
// gradients everywhere, input gradients above the first layer); critics forward on (o,u), (o,mu) and
// (target) (o2,mu'), backward for the critic loss (as the actors) and for the actor loss (input gradients only).
double update_flops(const LearnerConfig &cfg, const EnvShape &env) {
  auto macs = [&](uint32_t in, uint32_t out, uint64_t &first) {
    uint64_t total = 0;
    uint32_t prev = in;
    for (uint32_t h : cfg.hidden) {
      total += uint64_t(prev) * h;
      if (prev == in) first = total;
      prev = h;
    }
    return total + uint64_t(prev) * out;
  };
  uint64_t a_first = 0, c_first = 0;
  const uint64_t a = macs(env.obs_dim + env.goal_dim, env.action_dim, a_first);
  const uint64_t c = macs(env.obs_dim + env.goal_dim + env.action_dim, 1, c_first);
  const double per_sample = double(cfg.actors) * (4 * a - a_first) + double(cfg.critics) * (6 * c - c_first);
  return 2.0 * per_sample * cfg.batch_size;
}

void BM_Update(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  aacher_goal_reward reward{};
  reward.goal_dim = kGoal;
  reward.compute_reward = reward_fn;
  LearnerConfig cfg;  // paper defaults: batch 256, 3 x 256, LayerNorm
  cfg.actors = cfg.critics = members;
  cfg.threads = threads;
  EnvShape env;
  env.obs_dim = kObs;
  env.goal_dim = kGoal;
  env.action_dim = kAction;
  env.max_episode_steps = kT;
  env.action_low.assign(kAction, -1.0f);
  env.action_high.assign(kAction, 1.0f);
  env.env_id = "bench";
  Learner learner(members == 1 ? "ddpg_her" : "aacher", cfg, env, &reward, 1);
  Rng rng(2);
  std::vector<float> obs((kT + 1) * kObs), ag((kT + 1) * kGoal), g(kT * kGoal), u(kT * kAction);
  for (int e = 0; e < 20; ++e) {
    for (float &x : obs) x = rng.normal();
    for (float &x : ag) x = 0.1f * rng.normal();
    for (float &x : g) x = 0.1f * rng.normal();
    for (float &x : u) x = rng.uniform(-1.0f, 1.0f);
    const aacher_episode ep{kT, obs.data(), ag.data(), g.data(), u.data()};
    learner.store_episodes(1, &ep);
  }
  learner.train(2);  // warm up (first-touch of buffers, Eigen's blocking)

  for (auto _ : state) learner.train(1);
  state.SetItemsProcessed(state.iterations());  // items_per_second = updates/s
  const double flops = update_flops(cfg, env);
  state.counters["GFLOP"] = flops * 1e-9;
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9 * double(state.iterations()), benchmark::Counter::kIsRate);
}

// The yardstick: one dense 256 x 256 x 256 float GEMM (DESIGN.md section 7: about 135-150 GFLOP/s).
void BM_Gemm256(benchmark::State &state) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(256, 256), b = Eigen::MatrixXf::Random(256, 256), c(256, 256);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * 256 * 256 * 256 * 1e-9 * double(state.iterations()),
                                                 benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Gemm256);

}  // namespace

BENCHMARK(BM_Update)
    ->ArgNames({"members", "threads"})
    ->Args({1, 1})
    ->Args({1, 2})
    ->Args({10, 1})
    ->Args({10, 2})
    ->Args({20, 1})
    ->Args({20, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    // On a loaded machine the fastest repetition is the best estimate of the unloaded time.
    ->ComputeStatistics("min", [](const std::vector<double> &v) { return *std::min_element(v.begin(), v.end()); });

BENCHMARK_MAIN();
