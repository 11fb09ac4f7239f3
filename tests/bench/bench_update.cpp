// The learning core against this CPU's limit. First the measured peak of one core (independent FMAs in
// registers; vdpbf16ps where the CPU has it), printed in the context and used by every row's `of_peak`
// (achieved GFLOP/s / (peak x threads)). Then:
//   BM_Gemm     the kernels on one layer's products (batch 256, 256 x 256): forward (with the LayerNorm
//               epilogue), weight gradient, input gradient
//   BM_Update   one update = one HER batch sampled, critic + actor gradients, both Adam steps; Push-sized inputs
//               (obs 25, goal 3, action 4), batch 256, 3 x 256 hidden with LayerNorm; A1C1, A10C10, A20C20 on
//               1 and 2 threads; the bf16 rows only where the CPU has avx512_bf16
//   BM_UpdateParts  where an update's time goes: part 0 the forward passes and losses alone, part 1 the
//               gradients too (no Adam step); the update minus part 1 is the Adam steps
//   BM_UpdateNoLayerNorm  the same without LayerNorm (the experiments' `layernorm: false`): A1C1, A3C3, A10C10,
//               batch 256, 1 thread
//   BM_UpdateBaselines  the same for baselines' regime in one process (configs/baselines/*.yaml): DDPG+HER,
//               batch 4864, no LayerNorm; 1 and 2 threads
//   BM_Act      one act() on 2 observations, as in a rollout, its networks in cache from the call before
//   BM_ActCold  the same with the caches emptied before each call (64 MiB written), as after an update or a
//               busy neighbour: the networks come from memory
// On a shared machine run it with repetitions and read the _min rows:
//   bench_update --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "aacher/learning/learner.hpp"
#include "kernels/kernels.hpp"

using namespace aacher::learning;
using aacher::Rng;
using aacher::ThreadPool;

namespace {

constexpr uint32_t kObs = 25, kGoal = 3, kAction = 4, kT = 50;

double g_fp32_peak = 0.0, g_bf16_peak = 0.0;  // GFLOP/s of one core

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

void report(benchmark::State &state, double flops, unsigned threads, bool bf16) {
  const double peak = (bf16 ? g_bf16_peak : g_fp32_peak) * threads;
  const double its = double(state.iterations());
  state.counters["GFLOP"] = flops * 1e-9;
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9 * its, benchmark::Counter::kIsRate);
  if (peak > 0) state.counters["of_peak"] = benchmark::Counter(flops * 1e-9 * its / peak, benchmark::Counter::kIsRate);
}

EnvShape push_env() {
  EnvShape env;
  env.obs_dim = kObs;
  env.goal_dim = kGoal;
  env.action_dim = kAction;
  env.max_episode_steps = kT;
  env.action_low.assign(kAction, -1.0f);
  env.action_high.assign(kAction, 1.0f);
  env.env_id = "bench";
  return env;
}

// A learner with 20 random episodes stored: the paper's defaults (batch 256, 3 x 256, LayerNorm), or the given
// batch without LayerNorm (batch 0: the default batch).
std::unique_ptr<Learner> make_learner(uint32_t members, uint32_t threads, Matmul matmul, aacher_goal_reward *reward,
                                      bool layernorm = true, uint32_t batch = 0) {
  reward->goal_dim = kGoal;
  reward->compute_reward = reward_fn;
  LearnerConfig cfg;
  cfg.actors = cfg.critics = members;
  cfg.threads = threads;
  cfg.matmul = matmul;
  cfg.layernorm = layernorm;
  if (batch) cfg.batch_size = batch;
  auto learner = std::make_unique<Learner>(members == 1 ? "ddpg_her" : "aacher", cfg, push_env(), reward, 1);
  Rng rng(2);
  std::vector<float> obs((kT + 1) * kObs), ag((kT + 1) * kGoal), g(kT * kGoal), u(kT * kAction);
  for (int e = 0; e < 20; ++e) {
    for (float &x : obs) x = rng.normal();
    for (float &x : ag) x = 0.1f * rng.normal();
    for (float &x : g) x = 0.1f * rng.normal();
    for (float &x : u) x = rng.uniform(-1.0f, 1.0f);
    const aacher_episode ep{kT, obs.data(), ag.data(), g.data(), u.data()};
    learner->store_episodes(1, &ep);
  }
  return learner;
}

void BM_Update(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  const bool bf16 = state.range(2) != 0;
  if (bf16 && g_bf16_peak <= 0) {
    state.SkipWithError("this CPU has no avx512_bf16");
    return;
  }
  aacher_goal_reward reward{};
  auto learner = make_learner(members, threads, bf16 ? Matmul::bf16 : Matmul::fp32, &reward);
  learner->train(2);  // warm up (first touch of the buffers)
  for (auto _ : state) learner->train(1);
  state.SetItemsProcessed(state.iterations());  // items_per_second = updates/s
  report(state, update_flops(learner->config(), learner->env()), threads, bf16);
}

void BM_UpdateParts(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  const bool gradients = state.range(2) != 0;
  aacher_goal_reward reward{};
  auto learner = make_learner(members, threads, Matmul::fp32, &reward);
  Batch batch;
  learner->sample_batch(batch);
  LearnerProbe probe(*learner);
  learner->train(2);
  for (auto _ : state) {
    if (gradients)
      learner->compute_gradients(batch);
    else
      probe.evaluate(batch);
  }
  state.SetLabel(gradients ? "forward, losses, gradients" : "forward, losses");
}

// The experiments' networks (`layernorm: false`), batch 256.
void BM_UpdateNoLayerNorm(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  aacher_goal_reward reward{};
  auto learner = make_learner(members, threads, Matmul::fp32, &reward, false);
  learner->train(2);
  for (auto _ : state) learner->train(1);
  state.SetItemsProcessed(state.iterations());
  report(state, update_flops(learner->config(), learner->env()), threads, false);
}

// Baselines' 19 workers in one process (configs/baselines/*.yaml): DDPG+HER, batch 4864 = 19 x 256, no LayerNorm.
void BM_UpdateBaselines(benchmark::State &state) {
  const uint32_t threads = uint32_t(state.range(0));
  aacher_goal_reward reward{};
  auto learner = make_learner(1, threads, Matmul::fp32, &reward, false, 4864);
  learner->train(2);
  for (auto _ : state) learner->train(1);
  state.SetItemsProcessed(state.iterations());
  report(state, update_flops(learner->config(), learner->env()), threads, false);
}

void BM_Act(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0)), threads = uint32_t(state.range(1));
  aacher_goal_reward reward{};
  auto learner = make_learner(members, threads, Matmul::fp32, &reward);
  std::vector<float> obs(2 * kObs, 0.1f), goal(2 * kGoal, 0.2f), action(2 * kAction);
  for (auto _ : state) learner->act(2, obs.data(), goal.data(), true, action.data(), nullptr);
  state.SetItemsProcessed(state.iterations());
}

void BM_ActCold(benchmark::State &state) {
  const uint32_t members = uint32_t(state.range(0));
  aacher_goal_reward reward{};
  auto learner = make_learner(members, 1, Matmul::fp32, &reward);
  std::vector<float> obs(2 * kObs, 0.1f), goal(2 * kGoal, 0.2f), action(2 * kAction);
  std::vector<char> other(64u << 20);
  unsigned char round = 0;
  for (auto _ : state) {
    state.PauseTiming();
    for (size_t i = 0; i < other.size(); i += 64) other[i] = char(round + i);
    ++round;
    benchmark::ClobberMemory();
    state.ResumeTiming();
    learner->act(2, obs.data(), goal.data(), true, action.data(), nullptr);
  }
  state.SetItemsProcessed(state.iterations());
}

// One layer's products on batch 256: which = 0 forward (W X + b, LayerNorm, ReLU), 1 dW = dZ X^T, 2 dX = W^T dZ.
void BM_Gemm(benchmark::State &state) {
  const int which = int(state.range(0));
  const kernels::Table &t = kernels::select();
  const long n = 256, h = 256;
  std::vector<float> w(h * h, 0.01f), x(h * n, 0.5f), c(h * n), bias(h, 0.1f), gain(h, 1.0f), beta(h, 0.0f),
      xhat(h * n), rstd(n);
  for (size_t i = 0; i < w.size(); ++i) w[i] = 0.01f * float(int(i % 17) - 8);
  kernels::Gemm g;
  g.m = h, g.n = n, g.k = h, g.a = w.data(), g.lda = h, g.b = x.data(), g.ldb = h, g.c = c.data(), g.ldc = h;
  kernels::Epi e;
  if (which == 0) {
    g.init = kernels::Init::bias, g.bias = bias.data();
    e.kind = kernels::Epilogue::layernorm_relu, e.gain = gain.data(), e.beta = beta.data();
    e.xhat = xhat.data(), e.rstd = rstd.data();
  } else if (which == 1) {
    g.tb = true;
  } else {
    g.ta = true;
  }
  for (auto _ : state) {
    t.gemm(g, e);
    benchmark::DoNotOptimize(c.data());
  }
  state.SetLabel(std::string(t.name) + (which == 0 ? " forward+LayerNorm" : which == 1 ? " dW = dZ X^T" : " dX = W^T dZ"));
  report(state, 2.0 * h * h * n, 1, false);
}

}  // namespace

BENCHMARK(BM_Gemm)->ArgName("product")->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Update)
    ->ArgNames({"members", "threads", "bf16"})
    ->Args({1, 1, 0})
    ->Args({1, 2, 0})
    ->Args({10, 1, 0})
    ->Args({10, 2, 0})
    ->Args({20, 1, 0})
    ->Args({20, 2, 0})
    ->Args({1, 1, 1})
    ->Args({10, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    // On a loaded machine the fastest repetition is the best estimate of the unloaded time.
    ->ComputeStatistics("min", [](const std::vector<double> &v) { return *std::min_element(v.begin(), v.end()); });
BENCHMARK(BM_UpdateParts)
    ->ArgNames({"members", "threads", "part"})
    ->ArgsProduct({{1, 10}, {1}, {0, 1}})
    ->Args({10, 2, 0})
    ->Args({10, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->ComputeStatistics("min", [](const std::vector<double> &v) { return *std::min_element(v.begin(), v.end()); });
BENCHMARK(BM_UpdateNoLayerNorm)
    ->ArgNames({"members", "threads"})
    ->Args({1, 1})
    ->Args({3, 1})
    ->Args({10, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->ComputeStatistics("min", [](const std::vector<double> &v) { return *std::min_element(v.begin(), v.end()); });
BENCHMARK(BM_UpdateBaselines)
    ->ArgName("threads")
    ->DenseRange(1, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->ComputeStatistics("min", [](const std::vector<double> &v) { return *std::min_element(v.begin(), v.end()); });
BENCHMARK(BM_Act)->ArgNames({"members", "threads"})->Args({1, 1})->Args({10, 1})->Args({10, 2})->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK(BM_ActCold)->ArgName("members")->Arg(1)->Arg(10)->Unit(benchmark::kMicrosecond)->UseRealTime();

int main(int argc, char **argv) {
  benchmark::Initialize(&argc, argv);
  const kernels::Table &t = kernels::select();
  g_fp32_peak = t.fma_peak(0.3);
  if (t.bf16_peak) g_bf16_peak = t.bf16_peak(0.3);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", g_fp32_peak);
  benchmark::AddCustomContext("kernels", std::string(t.name) + " (this CPU: " + kernels::available() + ")");
  benchmark::AddCustomContext("fp32_fma_peak_gflops_per_core", buf);
  std::snprintf(buf, sizeof buf, "%.1f", g_bf16_peak);
  benchmark::AddCustomContext("bf16_peak_gflops_per_core", t.bf16_peak ? buf : "none (no avx512_bf16)");
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
