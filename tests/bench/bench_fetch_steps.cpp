// Env steps per second of the bullet_fetch tasks (one instance per thread, random actions, a reset every 50
// steps included). Loads the plugin as a host does: dlopen + the entry symbol. Where mujoco_fetch is built and
// AACHER_GYMNASIUM_FETCH names Gymnasium-Robotics' envs/assets/fetch folder, its MujocoFetch* tasks on their own
// models too, for the same work in MuJoCo.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <random>

#include "fetch_env.hpp"

namespace {

void steps_of(benchmark::State &state, fetch_test::Env &env) {
  std::mt19937 rng(static_cast<unsigned>(state.thread_index()) + 1);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<std::array<float, 4>> actions(1000);
  for (auto &a : actions) a = {u(rng), u(rng), u(rng), u(rng)};
  env.reset(static_cast<uint64_t>(state.thread_index()));
  size_t t = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    const aacher_step_result r = env.step(actions[t++ % actions.size()]);
    ++steps;
    if (r.truncated) env.reset(AACHER_SEED_NONE);
  }
  state.SetItemsProcessed(steps);  // items/s = env steps/s (per thread)
}

void env_steps(benchmark::State &state, const char *id) {
  fetch_test::Env env(id);
  steps_of(state, env);
}

// The earlier object tasks (no floor, the accumulated grip command), for what the current ones cost more.
void earlier_env_steps(benchmark::State &state, const char *id) {
  fetch_test::Env env(id, {{"floor", "false"}, {"grip_command", "accumulated"}});
  steps_of(state, env);
}

}  // namespace

BENCHMARK_CAPTURE(env_steps, FetchReach, "FetchReach")->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(env_steps, FetchPush, "FetchPush")->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(env_steps, FetchSlide, "FetchSlide")->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(env_steps, FetchPickAndPlace, "FetchPickAndPlace")->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(earlier_env_steps, FetchPush_earlier, "FetchPush")->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(earlier_env_steps, FetchPickAndPlace_earlier, "FetchPickAndPlace")
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime();
// Two instances on two threads (each its own env): per-thread rate, and the total over both.
BENCHMARK_CAPTURE(env_steps, FetchPush_2threads, "FetchPush")->Unit(benchmark::kMicrosecond)->UseRealTime()->Threads(2);

int main(int argc, char **argv) {
#ifdef MUJOCO_FETCH_PLUGIN
  if (const char *assets = std::getenv("AACHER_GYMNASIUM_FETCH"))
    for (const char *id : {"MujocoFetchPush", "MujocoFetchPickAndPlace"})
      benchmark::RegisterBenchmark((std::string("env_steps/") + id).c_str(),
                                   [id, assets](benchmark::State &state) {
                                     fetch_test::Env env(id, {{"assets", assets}}, MUJOCO_FETCH_PLUGIN);
                                     steps_of(state, env);
                                   })
          ->Unit(benchmark::kMicrosecond)
          ->UseRealTime();
#endif
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
