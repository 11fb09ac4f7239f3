// A real training epoch against its parts. BM_Epoch runs `aacher train --profile` (the CLI itself, a child
// process) for one epoch of a config and reads its cost per update, per act() and per env step from progress.csv;
// the other rows time the same agent and env (the same resolved config, so the same members, batch, LayerNorm
// and threads) one call at a time in this process:
//   BM_Update   train(1) (one HER batch sampled, one update) after 20 exploring episodes of the env
//   BM_Act      act() for episodes_per_cycle states with exploration (the rollouts' call)
//   BM_ActQ     act() for as many states without exploration and with q (the test episodes' call)
//   BM_EnvStep  one env step, random actions, a reset every T steps (included)
// After them the summary: the epoch's seconds beside updates x BM_Update + env steps x BM_EnvStep + acts x
// BM_Act (BM_ActQ for the test episodes), so what the loop adds to its parts stays measured.
//
//   bench_epoch [CONFIG] [--set KEY=VALUE]... [Google Benchmark flags]
// Without CONFIG: configs/fetch_push_ddpg_her.yaml as A10C10 on one worker (configs/sweeps/object_ensembles.yaml's
// settings on the task as it is), 1 epoch of 10 cycles; --set adds to those (`--set train.cycles=50` makes it a
// whole epoch of that schedule). The epoch runs without checkpoints (train.checkpoint_every=0) in a temporary folder.
#include <benchmark/benchmark.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "plugins/plugin_host.hpp"
#include "run/progress.hpp"
#include "run/rollout.hpp"
#include "run/session.hpp"
#include "run/train_config.hpp"

extern char **environ;

namespace fs = std::filesystem;
using namespace aacher::host;

namespace {

std::string g_config;
std::vector<std::string> g_sets;

// What the summary needs, filled by the rows as they run (seconds per call; 0 = the row did not run).
struct Measured {
  double update = 0, act = 0, act_q = 0, step = 0;
  double update_cpu = 0, act_cpu = 0, act_q_cpu = 0, step_cpu = 0;  // process CPU seconds per call
  bool epoch = false;
  double cpu_s = 0;  // the child's CPU seconds (all its threads), from start to exit
  double epoch_s = 0, train_s = 0, act_s = 0, env_s = 0, overlap_s = 0;
  double updates = 0, explore_acts = 0, test_acts = 0, steps = 0;
  std::string log;
} g;

int64_t train_int(const ResolvedConfig &rc, const char *key) { return rc.train.find(key)->i; }

// The config, its plugins, one env instance and one set-up agent, as `aacher train` makes them.
struct Setup {
  PluginHost ph;
  ResolvedConfig rc;
  std::unique_ptr<EnvBatch> envs;
  aacher_goal_reward *reward = nullptr;
  aacher_agent *agent = nullptr;

  explicit Setup(uint32_t instances) {
    ph.load_all(default_search_path());
    rc = load_config(g_config, g_sets, ph, train_params());
    std::vector<aacher_env *> made;
    for (uint32_t i = 0; i < instances; ++i) made.push_back(make_env());
    envs = std::make_unique<EnvBatch>(std::move(made), rc.env.id, unsigned(train_int(rc, "rollout_threads")));
    reward = make_reward(envs->env(0), envs->layout(), rc.env.id);
    std::string error;
    agent = static_cast<aacher_agent *>(ph.create(*rc.agent.library, rc.agent.desc, rc.agent.settings.view(), error));
    if (!agent) throw std::runtime_error("agent: " + error);
    setup_agent(*agent, envs->layout(), reward, rc.env.id, rc.seed, 0, uint32_t(train_int(rc, "agent_threads")));
  }
  ~Setup() {
    if (agent) agent->destroy(agent);
    if (reward) reward->destroy(reward);
  }
  aacher_env *make_env() {
    std::string error;
    auto *e = static_cast<aacher_env *>(ph.create(*rc.env.library, rc.env.desc, rc.env.settings.view(), error));
    if (!e) throw std::runtime_error("env: " + error);
    return e;
  }
  // Exploring episodes into the replay, as the training loop stores them.
  void store(int episodes) {
    std::vector<Episode> eps;
    bool warned = false;
    for (int k = 0; k < episodes; k += int(envs->size())) {
      std::vector<uint64_t> seeds;
      for (uint32_t i = 0; i < envs->size(); ++i) seeds.push_back(uint64_t(1000 + k + i));
      envs->run(*agent, seeds, true, false, eps);
      store_episodes(*agent, eps, warned);
    }
  }
};

void fail(benchmark::State &state, const std::exception &e) { state.SkipWithError(e.what()); }

void BM_Update(benchmark::State &state) {
  try {
    Setup s(1);
    s.store(20);
    if (s.agent->train(s.agent, 2) != AACHER_OK) throw std::runtime_error(agent_error(*s.agent, "train"));  // first touch
    for (auto _ : state)
      if (s.agent->train(s.agent, 1) != AACHER_OK) throw std::runtime_error(agent_error(*s.agent, "train"));
  } catch (const std::exception &e) {
    fail(state, e);
  }
}

// act() on n real states (the envs' first observations) with or without exploration and q.
void act_row(benchmark::State &state, bool explore) {
  Setup s(1);
  s.store(20);
  const GoalLayout &L = s.envs->layout();
  const uint32_t n = uint32_t(train_int(s.rc, "episodes_per_cycle"));
  std::vector<float> obs, goal, action(size_t(n) * L.action_dim), q(n);
  std::vector<Episode> eps;
  s.envs->run(*s.agent, {7}, false, false, eps);
  for (uint32_t k = 0; k < n; ++k) {
    const Episode &e = eps[0];
    const uint32_t t = k % e.steps;
    obs.insert(obs.end(), e.obs.begin() + size_t(t) * L.obs_dim, e.obs.begin() + size_t(t + 1) * L.obs_dim);
    goal.insert(goal.end(), e.g.begin() + size_t(t) * L.goal_dim, e.g.begin() + size_t(t + 1) * L.goal_dim);
  }
  for (auto _ : state)
    if (s.agent->act(s.agent, n, obs.data(), goal.data(), explore ? 1 : 0, action.data(), explore ? nullptr : q.data()) !=
        AACHER_OK)
      throw std::runtime_error(agent_error(*s.agent, "act"));
  state.counters["states"] = double(n);
}

void BM_Act(benchmark::State &state) {
  try {
    act_row(state, true);
  } catch (const std::exception &e) {
    fail(state, e);
  }
}

void BM_ActQ(benchmark::State &state) {
  try {
    act_row(state, false);
  } catch (const std::exception &e) {
    fail(state, e);
  }
}

void BM_EnvStep(benchmark::State &state) {
  try {
    PluginHost ph;
    ph.load_all(default_search_path());
    const ResolvedConfig rc = load_config(g_config, g_sets, ph, train_params());
    std::string error;
    auto *env = static_cast<aacher_env *>(ph.create(*rc.env.library, rc.env.desc, rc.env.settings.view(), error));
    if (!env) throw std::runtime_error("env: " + error);
    EnvBatch one({env}, rc.env.id, 1);  // owns the instance; its layout sizes the buffers
    const GoalLayout &L = one.layout();
    std::vector<std::vector<float>> tensors;
    std::vector<float *> ptrs;
    for (uint32_t n : L.tensor_numel) tensors.emplace_back(n);
    for (auto &t : tensors) ptrs.push_back(t.data());
    std::mt19937 rng(1);
    std::vector<float> actions(size_t(1000) * L.action_dim);
    for (size_t k = 0; k < actions.size(); ++k) {
      const uint32_t j = uint32_t(k % L.action_dim);
      actions[k] = std::uniform_real_distribution<float>(L.action_low[j], L.action_high[j])(rng);
    }
    if (env->reset(env, 1, ptrs.data()) != AACHER_OK) throw std::runtime_error("reset: " + env_error(*env));
    uint32_t t = 0;
    size_t a = 0;
    for (auto _ : state) {
      aacher_step_result r{};
      if (env->step(env, &actions[a], ptrs.data(), &r) != AACHER_OK) throw std::runtime_error("step: " + env_error(*env));
      a = (a + L.action_dim) % actions.size();
      if (++t == L.max_episode_steps || r.terminated || r.truncated) {
        t = 0;
        if (env->reset(env, AACHER_SEED_NONE, ptrs.data()) != AACHER_OK)
          throw std::runtime_error("reset: " + env_error(*env));
      }
    }
  } catch (const std::exception &e) {
    fail(state, e);
  }
}

double column_of(const CsvTable &t, const std::string &name) {
  for (size_t c = 0; c < t.header.size(); ++c)
    if (t.header[c] == name && !t.rows.empty() && c < t.rows.back().size()) return std::stod(t.rows.back()[c]);
  return NAN;
}

void BM_Epoch(benchmark::State &state) {
  try {
    PluginHost ph;
    ph.load_all(default_search_path());
    const ResolvedConfig rc = load_config(g_config, g_sets, ph, train_params());
    char tmpl[] = "/tmp/bench_epoch_XXXXXX";
    if (!mkdtemp(tmpl)) throw std::runtime_error("mkdtemp failed");
    const std::string dir = tmpl, run_dir = dir + "/run", log = dir + "/train.log";
    for (auto _ : state) {
      std::vector<std::string> args = {BENCH_AACHER_BIN, "train", g_config, "--profile", "--overwrite", "--run-dir", run_dir};
      for (const std::string &s : g_sets) args.insert(args.end(), {"--set", s});
      args.insert(args.end(), {"--set", "train.epochs=1", "--set", "train.checkpoint_every=0"});
      std::vector<char *> argv;
      for (std::string &a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      posix_spawn_file_actions_adddup2(&fa, 1, 2);
      pid_t pid = 0;
      const int err = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      if (err != 0) throw std::runtime_error(std::string("cannot start ") + argv[0]);
      int status = 0;
      rusage ru{};
      wait4(pid, &status, 0, &ru);
      g.cpu_s = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) + 1e-6 * double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
        throw std::runtime_error("aacher train failed; its output is in " + log);
    }
    const CsvTable t = read_csv(run_dir + "/progress.csv");
    std::string error;
    auto *env = static_cast<aacher_env *>(ph.create(*rc.env.library, rc.env.desc, rc.env.settings.view(), error));
    if (!env) throw std::runtime_error("env: " + error);
    const double steps = EnvBatch({env}, rc.env.id, 1).layout().max_episode_steps;
    const double cycles = double(train_int(rc, "cycles")), epc = double(train_int(rc, "episodes_per_cycle"));
    const double tests = double(train_int(rc, "test_episodes"));
    g.epoch = true;
    g.epoch_s = column_of(t, "time/epoch_s");
    g.train_s = column_of(t, "time/train_s");
    g.act_s = column_of(t, "time/act_s");
    g.env_s = column_of(t, "time/env_s");
    g.overlap_s = column_of(t, "time/overlap_s");
    g.updates = cycles * double(train_int(rc, "batches_per_cycle"));
    g.explore_acts = cycles * steps;
    g.test_acts = std::ceil(tests / epc) * steps;
    g.steps = (cycles * epc + tests) * steps;
    g.log = log;
    state.counters["update_ms"] = 1e3 * g.train_s / g.updates;
    state.counters["act_us"] = 1e6 * g.act_s / (g.explore_acts + g.test_acts);
    state.counters["env_step_us"] = 1e6 * g.env_s / g.steps;
    state.counters["epoch_s"] = g.epoch_s;
  } catch (const std::exception &e) {
    fail(state, e);
  }
}

// Seconds per iteration of the fastest repetition of each row (a shared machine's best estimate).
class Collect : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run> &runs) override {
    for (const Run &r : runs) {
      if (r.error_occurred || r.run_type != Run::RT_Iteration || r.iterations == 0) continue;
      const double unit = benchmark::GetTimeUnitMultiplier(r.time_unit);
      const double s = r.GetAdjustedRealTime() / unit, cpu = r.GetAdjustedCPUTime() / unit;
      const std::string name = r.benchmark_name();
      const bool update = name.rfind("BM_Update", 0) == 0, act_q = name.rfind("BM_ActQ", 0) == 0;
      const bool act = !act_q && name.rfind("BM_Act", 0) == 0, step = name.rfind("BM_EnvStep", 0) == 0;
      double *slot = update ? &g.update : act_q ? &g.act_q : act ? &g.act : step ? &g.step : nullptr;
      double *cpu_slot = update ? &g.update_cpu : act_q ? &g.act_q_cpu : act ? &g.act_cpu : step ? &g.step_cpu : nullptr;
      if (slot && (*slot == 0 || s < *slot)) *slot = s, *cpu_slot = cpu;
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

void print_summary() {
  if (!g.epoch || g.update == 0 || g.act == 0 || g.act_q == 0 || g.step == 0) {
    std::printf("\nsummary: needs every row (BM_Update, BM_Act, BM_ActQ, BM_EnvStep, BM_Epoch)\n");
    return;
  }
  const double acts_bench = g.explore_acts * g.act + g.test_acts * g.act_q;
  const double sum = g.updates * g.update + g.steps * g.step + acts_bench;
  auto row = [](const char *what, double in_run, double bench, double scale, const char *unit) {
    std::printf("  %-28s %10.3f %-3s %10.3f %-3s  %.2fx\n", what, in_run * scale, unit, bench * scale, unit,
                in_run / bench);
  };
  std::printf("\nthe epoch (%s) against its parts:   in the run      alone     ratio\n", g.log.c_str());
  row("per update (train())", g.train_s / g.updates, g.update, 1e3, "ms");
  row("per act()", g.act_s / (g.explore_acts + g.test_acts), acts_bench / (g.explore_acts + g.test_acts), 1e6, "us");
  row("per env step", g.env_s / g.steps, g.step, 1e6, "us");
  std::printf("  %.0f updates, %.0f env steps, %.0f + %.0f acts (exploring + test)\n", g.updates, g.steps,
              g.explore_acts, g.test_acts);
  std::printf("  epoch %.2f s; updates x BM_Update + env steps x BM_EnvStep + acts x BM_Act(Q) = %.2f s; "
              "ratio %.3f\n", g.epoch_s, sum, g.epoch_s / sum);
  // CPU seconds say the same where other processes take a share of the cores; the run's include its start
  // (plugins, the agent's setup), so they are an upper bound.
  const double cpu_sum = g.updates * g.update_cpu + g.steps * g.step_cpu + g.explore_acts * g.act_cpu +
                         g.test_acts * g.act_q_cpu;
  std::printf("  CPU: the run %.2f s (its whole process); the same sum in CPU seconds %.2f s; ratio %.3f\n", g.cpu_s,
              cpu_sum, g.cpu_s / cpu_sum);
  if (std::isfinite(g.overlap_s))
    std::printf("  (schedule overlapped: %.2f s of rollouts ran beside train())\n", g.overlap_s);
}

}  // namespace

BENCHMARK(BM_Update)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime()->MinTime(1.0);
BENCHMARK(BM_Act)->Unit(benchmark::kMicrosecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_ActQ)->Unit(benchmark::kMicrosecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_EnvStep)->Unit(benchmark::kMicrosecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_Epoch)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

int main(int argc, char **argv) {
  // Our arguments first (CONFIG, --set KEY=VALUE); the rest go to Google Benchmark.
  std::vector<char *> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--set" && i + 1 < argc) {
      g_sets.push_back(argv[++i]);
    } else if (a.rfind("--", 0) != 0 && g_config.empty()) {
      g_config = a;
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (g_config.empty()) {
    g_config = std::string(BENCH_SOURCE_DIR) + "/configs/fetch_push_ddpg_her.yaml";
    const std::vector<std::string> given = g_sets;  // after the defaults, so they override them
    g_sets = {"agent.id=aacher",          "agent.ensemble=A10C10",        "agent.polyak=0.95",
                "agent.layernorm=false",    "train.cycles=10",              "train.episodes_per_cycle=2",
                "train.batches_per_cycle=40", "train.test_episodes=10",     "train.agent_threads=1",
                "train.rollout_threads=1"};
    g_sets.insert(g_sets.end(), given.begin(), given.end());
  }
  int n = int(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::AddCustomContext("config", g_config);
  std::string sets;
  for (const std::string &s : g_sets) sets += (sets.empty() ? "" : " ") + s;
  benchmark::AddCustomContext("sets", sets);
  Collect reporter;
  try {
    benchmark::RunSpecifiedBenchmarks(&reporter);
  } catch (const std::exception &e) {
    std::fprintf(stderr, "bench_epoch: %s\n", e.what());
    return 1;
  }
  print_summary();
  benchmark::Shutdown();
  return 0;
}
