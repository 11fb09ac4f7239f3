// AuboReach env steps per second on one core, through the plugin's C ABI (dlopen), with random actions and a
// reset at every episode end. One step = one control period of the Simbody arm (0.1 s by default).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <stdexcept>
#include <string>

#include "plugin_support.hpp"

namespace {

aacher_env *make(const test_support::Overrides &overrides) {
  const test_support::Library &lib = test_support::library(AUBO_PLUGIN);
  const test_support::Settings settings(lib.descriptor("AuboReach"), overrides);
  std::string error;
  auto *env = static_cast<aacher_env *>(test_support::create(lib, "AuboReach", settings, &error));
  if (!env) throw std::runtime_error(error);
  return env;
}

void run(benchmark::State &state, aacher_env *env) {
  float obs[8], ag[4], dg[4];
  float *bufs[3] = {obs, ag, dg};
  uint64_t rs = 12345, seed = 1;
  env->reset(env, seed++, bufs);
  aacher_step_result r{};
  int64_t episodes = 0;
  for (auto _ : state) {
    float a[4];
    for (float &x : a) {
      rs = rs * 6364136223846793005ull + 1442695040888963407ull;
      x = static_cast<float>((static_cast<double>(rs >> 11) * 0x1.0p-53 * 2 - 1) * 1.7);
    }
    if (env->step(env, a, bufs, &r) != AACHER_OK) state.SkipWithError(env->last_error(env));
    if (r.truncated) {
      env->reset(env, seed++, bufs);
      ++episodes;
    }
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["episodes"] = static_cast<double>(episodes);
  env->destroy(env);
}

void BM_AuboReach(benchmark::State &state) { run(state, make({})); }
void BM_AuboReach_NoCollisionCheck(benchmark::State &state) { run(state, make({{"collisions", false}})); }
void BM_AuboReach_SemiExplicitEuler2ms(benchmark::State &state) {
  run(state, make({{"integrator", "semi_explicit_euler"}}));
}
void BM_AuboReach_Period50ms(benchmark::State &state) { run(state, make({{"control_period", 0.05}})); }

}  // namespace

BENCHMARK(BM_AuboReach)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AuboReach_NoCollisionCheck)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AuboReach_SemiExplicitEuler2ms)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_AuboReach_Period50ms)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
