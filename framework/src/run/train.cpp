// `aacher train`: epochs x cycles of exploring episodes, replay storage, training batches and a target update,
// then noise-free test episodes, a progress.csv row and a checkpoint after every epoch (docs/design.md, Algorithm).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <stdexcept>

#include "aacher/file_io.hpp"
#include "common/config_error.hpp"
#include "common/log.hpp"
#include "common/text.hpp"
#include "run/checkpoint.hpp"
#include "run/overlap.hpp"
#include "run/train.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

// What one epoch measured, before it becomes a row.
struct EpochStats {
  int64_t episodes = 0;         // this worker's exploring episodes (sim and hardware)
  double train_success = 0;     // how many of them ended in success
  int64_t hw_episodes = 0;      // the hardware ones that ran (failed ones are skipped)
  double hw_train_success = 0;  // and how many of them ended in success
  int64_t env_steps = 0;        // sim steps, exploring and test, for env/steps_per_s
  int64_t batches = 0;          // training batches
  double rollout_s = 0, train_s = 0;
  double store_s = 0;           // in store_episodes
  double act_s = 0, env_s = 0;  // in act() and in the sim envs' reset/step, exploring and test episodes
  double overlap_s = 0;         // schedule overlapped: seconds in which rollouts and train() ran at once
  TestResult test, hw_test;
  Clock::time_point t0;  // when the epoch started
};

// Seconds per phase over this process's epochs, for --profile.
struct Profile {
  int64_t epochs = 0;
  double wall = 0, act = 0, env = 0, store = 0, train = 0, checkpoint = 0, overlap = 0;
  double normaliser = 0, her_sample = 0, update = 0;  // the agent's own split (NaN sums when it has none)
};

// The hardware section (config/config.hpp): per cycle n = max(1, round(share x episodes_per_cycle)) of the
// exploring episodes run on its one instance, one after the other, after the other episodes_per_cycle - n on the
// sim instances; `evaluate` adds test episodes on it after each epoch or after the last. Its episodes use the
// agent's exploration noise and a real (or emulated) arm, so such a run is not reproducible.
HardwarePlan plan_hardware(const TrainRun &run) {
  HardwarePlan p;
  p.sim_episodes = run.cfg.episodes_per_cycle;
  if (!run.session.hardware) return p;
  const HardwareInputs &hw = run.inputs.hardware;
  if (hw.share > 0)
    p.train_episodes = std::clamp<int64_t>(std::llround(hw.share * double(run.cfg.episodes_per_cycle)), 1,
                                           run.cfg.episodes_per_cycle);
  p.sim_episodes -= p.train_episodes;
  p.each_epoch = hw.evaluate == "each_epoch" && hw.test_episodes > 0;
  p.at_end = hw.evaluate == "end" && hw.test_episodes > 0;
  log_info("hardware env '" + hw.env_id + "': " + std::to_string(p.train_episodes) + " of " +
           std::to_string(run.cfg.episodes_per_cycle) + " training episodes per cycle, " +
           (p.each_epoch ? std::to_string(hw.test_episodes) + " test episodes after each epoch"
            : p.at_end   ? std::to_string(hw.test_episodes) + " test episodes after the last epoch"
                         : std::string("no test episodes")) +
           " (not reproducible)");
  return p;
}

// Where a run that stops before its end can be continued from: its last checkpoint, with `then` before the
// command that continues it.
std::string resume_hint(const TrainRun &run, const std::string &then) {
  std::string latest;
  try {
    latest = read_latest(run.run_dir);
  } catch (const std::exception &) {  // --resume finds the newest intact one
  }
  if (latest.empty()) return "no checkpoint was written yet, so run it again from the start";
  return "its last checkpoint '" + (fs::path(checkpoints_dir(run.run_dir)) / latest).string() + "' is intact: " +
         then + "`aacher train --resume " + run.run_dir + "`";
}

// A hardware episode whose reset or step failed, or that a fault ended (fault_of()), is skipped with a warning; one
// more than hardware.max_failed_episodes in this process stops the run, between checkpoints, so its last
// checkpoint stays the one `--resume` continues from.
void skip_failed_hardware_episode(TrainRun &run, const EnvFailure &e, const std::string &what) {
  const HardwareInputs &hw = run.inputs.hardware;
  const std::string env = "hardware env '" + hw.env_id + "' (" + hw.plugin + ")";
  ++run.hw_failed;
  run.progress.clear();
  if (run.hw_failed <= hw.max_failed_episodes) {
    log_warn(env + ": " + what + " skipped (" + std::to_string(run.hw_failed) + " of hardware.max_failed_episodes " +
             std::to_string(hw.max_failed_episodes) + "): " + e.what());
    return;
  }
  throw std::runtime_error(env + ": " + std::to_string(run.hw_failed) + " hardware episodes failed, more than " +
                           "hardware.max_failed_episodes " + std::to_string(hw.max_failed_episodes) + "; the last, " +
                           what + ": " + e.what() + ". The run stops here; " +
                           resume_hint(run, "clear the fault, then "));
}

uint64_t seed_of(const TrainRun &run, SeedUse use, int64_t epoch, int64_t cycle, int64_t instance) {
  return derive_seed(run.inputs.seed, run.workers.rank, use, uint64_t(epoch), uint64_t(cycle), uint64_t(instance));
}

// The cycle's exploring episodes into `eps`: the sim instances in lock step, then the hardware share one by one
// (instances sim_episodes.. of the cycle: one arm, one episode at a time). With `snapshot` the sim episodes act
// with the agent's policy snapshot (the overlapped schedule, which has no hardware share).
void collect_episodes(TrainRun &run, int64_t epoch, int64_t cycle, const std::string &label, EpochStats &st,
                      std::vector<Episode> &eps, const aacher_policy_snapshot *snapshot = nullptr) {
  std::vector<uint64_t> seeds;
  for (int64_t i = 0; i < run.hardware.sim_episodes; ++i)
    seeds.push_back(seed_of(run, SeedUse::train_episode, epoch, cycle, i));
  const auto t0 = Clock::now();
  if (run.hardware.sim_episodes > 0)
    run.session.envs->run(*run.session.agent, seeds, true, false, eps, nullptr, snapshot);
  else
    eps.clear();
  st.rollout_s += seconds_since(t0);
  for (int64_t k = 0; k < run.hardware.train_episodes; ++k) {
    run.progress.show(label + " | cycle " + std::to_string(cycle + 1) + "/" + std::to_string(run.cfg.cycles) +
                      " | hardware episode " + std::to_string(k + 1) + "/" +
                      std::to_string(run.hardware.train_episodes));
    const uint64_t seed = seed_of(run, SeedUse::train_episode, epoch, cycle, run.hardware.sim_episodes + k);
    const std::string what =
        label + " cycle " + std::to_string(cycle + 1) + " hardware training episode " + std::to_string(k + 1);
    try {
      run.session.hardware->run(*run.session.agent, {seed}, true, false, run.hw_eps);
    } catch (const EnvFailure &e) {
      skip_failed_hardware_episode(run, e, what);
      continue;
    }
    if (const std::optional<EnvFailure> fault = fault_of(*run.session.hardware, run.hw_eps, 0)) {
      skip_failed_hardware_episode(run, *fault, what);
      continue;
    }
    ++st.hw_episodes;
    st.hw_train_success += run.hw_eps[0].success ? 1 : 0;
    eps.push_back(std::move(run.hw_eps[0]));
  }
  for (size_t k = 0; k < eps.size(); ++k) {
    st.train_success += eps[k].success ? 1 : 0;
    if (int64_t(k) < run.hardware.sim_episodes) st.env_steps += eps[k].steps;  // env/steps_per_s: the sim's
  }
  st.episodes += static_cast<int64_t>(eps.size());
}

// The terminal's progress line after "epoch E/N | cycle k/n": the run's exploring episodes so far (`episodes` on
// each worker, times the workers), the epoch's training batches per second, and the time left in the epoch and in
// the run, from this epoch's cycles so far (else the last epoch's) and the last epoch's tests ("?" while there is
// nothing to go by).
std::string progress_figures(const TrainRun &run, int64_t epoch, int64_t cycles_done, int64_t episodes,
                             const EpochStats &st) {
  const int64_t cycles = run.cfg.cycles;
  const double cycle_s = cycles_done > 0 ? seconds_since(st.t0) / double(cycles_done) : run.cycle_s;
  double epoch_left = -1, run_left = -1;
  if (cycle_s >= 0 && (run.tests_s >= 0 || cycles_done < cycles)) {
    const double tests_s = std::max(0.0, run.tests_s);  // unknown before the first tests: left out
    epoch_left = double(cycles - cycles_done) * cycle_s + tests_s;
    run_left = epoch_left + double(run.cfg.epochs - epoch - 1) * (double(cycles) * cycle_s + tests_s);
  }
  const double rate = st.train_s > 0 ? double(st.batches) / st.train_s : NAN;
  return " | episodes " + std::to_string(episodes * run.workers.size) + " | " +
         (std::isfinite(rate) ? fixed(rate, rate < 100 ? 1 : 0) : std::string("?")) + " updates/s | ETA epoch " +
         duration_text(epoch_left) + ", run " + duration_text(run_left);
}

void show_cycle(TrainRun &run, int64_t epoch, int64_t cycle, const std::string &label, const EpochStats &st) {
  run.progress.show(label + " | cycle " + std::to_string(cycle + 1) + "/" + std::to_string(run.cfg.cycles) +
                    progress_figures(run, epoch, cycle, run.train_episodes + st.episodes, st));
}

// The cycle's episodes (run.eps) into the replay in one store_episodes call (sim first).
void store_cycle(TrainRun &run, EpochStats &st) {
  const auto t_store = Clock::now();
  store_episodes(*run.session.agent, run.eps, run.warned_terminal);
  st.store_s += seconds_since(t_store);
}

void train_batches(TrainRun &run, EpochStats &st) {
  aacher_agent *agent = run.session.agent;
  const int64_t per_cycle = run.cfg.batches_per_cycle;
  const auto t0 = Clock::now();
  if (per_cycle > 0 && agent->train(agent, static_cast<uint32_t>(per_cycle)) != AACHER_OK)
    throw std::runtime_error(agent_error(*agent, "train"));
  st.train_s += seconds_since(t0);
}

// After the cycle's batches: the periodic sync check under MPI, one target update.
void finish_cycle(TrainRun &run, EpochStats &st) {
  aacher_agent *agent = run.session.agent;
  const int64_t per_cycle = run.cfg.batches_per_cycle;
  const int64_t before = run.train_batches + st.batches;
  st.batches += per_cycle;
  const int64_t every = run.cfg.sync_check_every;
  if (every > 0 && before / every != (before + per_cycle) / every)
    check_in_sync(run.workers, sync_probe(run), before + per_cycle, "at the periodic check");
  if (agent->update_targets(agent) != AACHER_OK) throw std::runtime_error(agent_error(*agent, "update_targets"));
}

// One cycle of the exact schedule: the exploring episodes, stored, the training batches, finish_cycle().
void run_cycle(TrainRun &run, int64_t epoch, int64_t cycle, const std::string &label, EpochStats &st) {
  check_interrupted();
  show_cycle(run, epoch, cycle, label, st);
  collect_episodes(run, epoch, cycle, label, st, run.eps);
  store_cycle(run, st);
  train_batches(run, st);
  finish_cycle(run, st);
}

// The epoch's cycles with the overlapped schedule (overlap.hpp): cycle 0's episodes are collected first; then in
// every cycle but the last, once its episodes are stored, the policy is frozen and cycle c+1's episodes are
// collected with it on another thread while this one runs cycle c's batches. The epoch ends as the exact one
// does (its last batches, then the tests with the trained policy), so checkpoints hold no pending episodes.
void run_cycles_overlapped(TrainRun &run, int64_t epoch, const std::string &label, EpochStats &st) {
  const aacher_policy_snapshot &snapshot = *run.snapshot;
  show_cycle(run, epoch, 0, label, st);
  collect_episodes(run, epoch, 0, label, st, run.eps);
  for (int64_t cycle = 0; cycle < run.cfg.cycles; ++cycle) {
    check_interrupted();  // the rollout thread checks too, between its steps (beside() rethrows its Interrupted)
    if (cycle > 0) show_cycle(run, epoch, cycle, label, st);
    store_cycle(run, st);
    if (cycle + 1 == run.cfg.cycles) {
      train_batches(run, st);
    } else {
      if (snapshot.take(run.session.agent) != AACHER_OK)
        throw std::runtime_error(snapshot_error(*run.session.agent, "take"));
      const double rollout0 = st.rollout_s, train0 = st.train_s;
      const auto t0 = Clock::now();
      beside([&] { collect_episodes(run, epoch, cycle + 1, label, st, run.next_eps, &snapshot); },
             [&] { train_batches(run, st); });
      st.overlap_s += (st.rollout_s - rollout0) + (st.train_s - train0) - seconds_since(t0);
    }
    finish_cycle(run, st);
    if (cycle + 1 < run.cfg.cycles) run.eps.swap(run.next_eps);
  }
}

void run_cycles(TrainRun &run, int64_t epoch, const std::string &label, EpochStats &st) {
  if (run.cfg.overlapped) {
    run_cycles_overlapped(run, epoch, label, st);
    return;
  }
  for (int64_t cycle = 0; cycle < run.cfg.cycles; ++cycle) run_cycle(run, epoch, cycle, label, st);
}

// The epoch's noise-free test episodes on the sim instances, then on the hardware env when it tests each epoch.
void run_epoch_tests(TrainRun &run, int64_t epoch, const std::string &label, EpochStats &st) {
  check_interrupted();
  const auto t0 = Clock::now();
  run.cycle_s = seconds_since(st.t0) / double(std::max<int64_t>(1, run.cfg.cycles));
  run.progress.set_suffix(progress_figures(run, epoch, run.cfg.cycles, run.train_episodes, st));
  st.test = run_tests(
      *run.session.envs, *run.session.agent, run.cfg.test_episodes,
      [&](int64_t j) { return seed_of(run, SeedUse::test_episode, epoch, 0, j); }, run.progress, label, st.rollout_s);
  st.env_steps += st.test.steps;
  if (run.hardware.each_epoch) {
    double hw_s = 0;  // not in env/steps_per_s
    st.hw_test = run_tests(
        *run.session.hardware, *run.session.agent, run.inputs.hardware.test_episodes,
        [&](int64_t j) { return seed_of(run, SeedUse::test_episode, epoch, 1, j); }, run.progress,
        label + " hardware", hw_s,
        [&](const EnvFailure &e) { skip_failed_hardware_episode(run, e, label + " hardware test episode"); });
  }
  run.progress.set_suffix("");
  run.progress.clear();
  run.tests_s = seconds_since(t0);
}

// The agent's metrics() after the columns already in the row (a name already there, or empty, is left out).
void append_agent_metrics(aacher_agent &agent, Row &row) {
  const aacher_metric *metrics = nullptr;
  uint32_t count = 0;
  if (agent.metrics(&agent, &metrics, &count) != AACHER_OK) throw std::runtime_error(agent_error(agent, "metrics"));
  for (uint32_t k = 0; k < count; ++k) {
    const std::string name = metrics[k].name ? metrics[k].name : "";
    bool taken = name.empty();
    for (const auto &[n, v] : row) taken = taken || n == name;
    if (!taken) row.push_back({name, metrics[k].value});
  }
}

// progress.csv's row of one epoch (baselines' column names; the header is fixed by the first row):
//   epoch               0-based epoch index
//   test/success_rate   mean over the epoch's test episodes of the last step's success
//   test/mean_Q         mean over every step of those episodes of act()'s q at the mean action
//   test/reward         the summed step reward of each of the epoch's test episodes, averaged over them
//   train/success_rate  mean over the epoch's exploring episodes of the last step's success
//   train/episode       exploring episodes so far (all workers)
//   hardware/...        with a hardware section: success_rate, mean_Q and reward (mean summed reward over all
//                       its test episodes) when it tests each epoch; train_success_rate when it has a share (over
//                       its training episodes that ran: failed ones are skipped; nan when none ran)
//   <agent metrics>     whatever metrics() reports after the tests, in its order
//   time/epoch_s, time/total_s (wall clock; total carries over a resume), train/updates_per_s (batches per
//   second inside train()), env/steps_per_s (sim steps per second of rollout time, act() included)
//   time/act_s, time/env_s, time/store_s, time/train_s: the epoch's seconds in act(), in the sim envs' reset and
//   step (exploring and test episodes), in store_episodes and in train() (what --profile sums)
//   time/overlap_s      schedule overlapped only: seconds in which rollouts and train() ran at once
// Under MPI the test/train values are means over the workers, the timing columns rank 0's.
Row epoch_row(TrainRun &run, int64_t epoch, const EpochStats &st, Clock::time_point epoch_t0) {
  std::vector<double> shared = {st.test.success_rate, st.test.mean_q, st.test.reward,
                                st.train_success / static_cast<double>(std::max<int64_t>(1, st.episodes))};
  run.workers.mean(shared);
  Row row = {{"epoch", double(epoch)},
             {"test/success_rate", shared[0]},
             {"test/mean_Q", shared[1]},
             {"test/reward", shared[2]},
             {"train/success_rate", shared[3]},
             {"train/episode", double(run.train_episodes * run.workers.size)}};
  if (run.hardware.each_epoch) {
    row.push_back({"hardware/success_rate", st.hw_test.success_rate});
    row.push_back({"hardware/mean_Q", st.hw_test.mean_q});
    row.push_back({"hardware/reward", st.hw_test.reward});
  }
  if (run.hardware.train_episodes > 0)
    row.push_back({"hardware/train_success_rate",
                   st.hw_episodes > 0 ? st.hw_train_success / double(st.hw_episodes) : double(NAN)});
  append_agent_metrics(*run.session.agent, row);
  row.push_back({"time/epoch_s", seconds_since(epoch_t0)});
  row.push_back({"time/total_s", run.total_before + seconds_since(run.t0)});
  row.push_back({"train/updates_per_s", st.train_s > 0 ? double(st.batches) / st.train_s : 0.0});
  row.push_back({"env/steps_per_s", st.rollout_s > 0 ? double(st.env_steps) / st.rollout_s : 0.0});
  row.push_back({"time/act_s", st.act_s});
  row.push_back({"time/env_s", st.env_s});
  row.push_back({"time/store_s", st.store_s});
  row.push_back({"time/train_s", st.train_s});
  if (run.cfg.overlapped) row.push_back({"time/overlap_s", st.overlap_s});
  return row;
}

double value_of(const Row &row, const std::string &name) {
  for (const auto &[n, v] : row)
    if (n == name) return v;
  return NAN;
}

// Rank 0: the row into progress.csv and the epoch's line on stdout.
void report_epoch(TrainRun &run, const std::string &label, const Row &row) {
  const std::vector<std::string> unknown = run.csv.append(row);
  if (!unknown.empty() && !run.warned_columns) {
    log_warn("progress.csv: the header is fixed by the first row; not recorded: " + join(unknown));
    run.warned_columns = true;
  }
  auto v = [&](const char *name, int decimals) { return fixed(value_of(row, name), decimals); };
  std::string hw_text;
  if (run.hardware.each_epoch)
    hw_text = " | hardware/success_rate " + v("hardware/success_rate", 3) + " | hardware/mean_Q " +
              v("hardware/mean_Q", 3) + " | hardware/reward " + v("hardware/reward", 2);
  std::printf("%s | test/success_rate %s | test/mean_Q %s | test/reward %s | train/success_rate %s%s | "
              "episodes %lld | %.1f s\n",
              label.c_str(), v("test/success_rate", 3).c_str(), v("test/mean_Q", 3).c_str(),
              v("test/reward", 2).c_str(), v("train/success_rate", 3).c_str(), hw_text.c_str(),
              static_cast<long long>(run.train_episodes * run.workers.size), value_of(row, "time/epoch_s"));
  std::fflush(stdout);
}

void add_to_profile(Profile &p, const Row &row, double checkpoint_s, double wall_s) {
  p.epochs += 1;
  p.wall += wall_s;
  p.act += value_of(row, "time/act_s");
  p.env += value_of(row, "time/env_s");
  p.store += value_of(row, "time/store_s");
  p.train += value_of(row, "time/train_s");
  p.checkpoint += checkpoint_s;
  const double overlap = value_of(row, "time/overlap_s");
  if (!std::isnan(overlap)) p.overlap += overlap;
  p.normaliser += value_of(row, "time/agent_normaliser_s");
  p.her_sample += value_of(row, "time/agent_her_sample_s");
  p.update += value_of(row, "time/agent_update_s");
}

// `train --profile`: where this process's time went, phase by phase (the agent's split where it reports one).
void print_profile(const Profile &p) {
  auto line = [&](const char *name, double s) {
    if (std::isnan(s)) return;
    std::printf("  %-44s %9.2f s  %5.1f %%\n", name, s, p.wall > 0 ? 100.0 * s / p.wall : 0.0);
  };
  std::printf("profile: %lld epoch(s), %.2f s\n", static_cast<long long>(p.epochs), p.wall);
  line("act() (rollouts and tests)", p.act);
  line("env reset/step (sim)", p.env);
  line("store_episodes", p.store);
  line("  of which the normalisers", p.normaliser);
  line("train()", p.train);
  line("  of which HER sampling", p.her_sample);
  line("  of which the updates", p.update);
  line("checkpoints (save, fsync)", p.checkpoint);
  if (p.overlap > 0) line("rollouts beside train() (counted twice above)", p.overlap);
  line("the rest (targets, metrics, rows, hardware)",
       p.wall - p.act - p.env - p.store - p.train - p.checkpoint + p.overlap);
  std::fflush(stdout);
}

bool checkpoint_due(const TrainConfig &cfg, int64_t epoch) {
  return cfg.checkpoint_every > 0 && ((epoch + 1) % cfg.checkpoint_every == 0 || epoch + 1 == cfg.epochs);
}

// `evaluate: end`: the hardware test episodes once after the last epoch, printed and in hardware_eval.csv.
void evaluate_hardware_at_end(TrainRun &run) {
  TerminalProgress progress;
  double hw_s = 0;
  const int64_t last = run.cfg.epochs - 1;
  const TestResult r = run_tests(
      *run.session.hardware, *run.session.agent, run.inputs.hardware.test_episodes,
      [&](int64_t j) { return seed_of(run, SeedUse::test_episode, last, 1, j); }, progress, "hardware", hw_s,
      [&](const EnvFailure &e) { skip_failed_hardware_episode(run, e, "hardware test episode after the last epoch"); });
  progress.clear();
  const std::string csv_text = "epoch,hardware/episodes,hardware/success_rate,hardware/mean_Q,hardware/reward\n" +
                               std::to_string(last) + "," + std::to_string(r.episodes) + "," +
                               format_value(r.success_rate) + "," + format_value(r.mean_q) + "," +
                               format_value(r.reward) + "\n";
  write_file_atomic((fs::path(run.run_dir) / "hardware_eval.csv").string(), csv_text);
  std::printf("hardware after epoch %lld | hardware/success_rate %s | hardware/mean_Q %s | hardware/reward %s | "
              "%lld episodes\n",
              static_cast<long long>(last + 1), fixed(r.success_rate, 3).c_str(), fixed(r.mean_q, 3).c_str(),
              fixed(r.reward, 2).c_str(), static_cast<long long>(r.episodes));
  std::fflush(stdout);
}

// The epochs from run.start_epoch on, each ending with its row and checkpoint.
void run_epochs(TrainRun &run, Profile &prof) {
  for (int64_t epoch = run.start_epoch; epoch < run.cfg.epochs; ++epoch) {
    const auto epoch_t0 = Clock::now();
    const std::string label = "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(run.cfg.epochs);
    EpochStats st;
    const double act0 = run.session.envs->act_s, env0 = run.session.envs->env_s;
    st.t0 = epoch_t0;
    run_cycles(run, epoch, label, st);
    run.train_episodes += st.episodes;
    run.train_batches += st.batches;
    run_epoch_tests(run, epoch, label, st);
    st.act_s = run.session.envs->act_s - act0;
    st.env_s = run.session.envs->env_s - env0;
    const Row row = epoch_row(run, epoch, st, epoch_t0);
    if (run.workers.writes()) report_epoch(run, label, row);
    const auto t_save = Clock::now();
    if (checkpoint_due(run.cfg, epoch)) save_epoch(run, epoch, value_of(row, "time/total_s"));
    add_to_profile(prof, row, seconds_since(t_save), seconds_since(epoch_t0));
  }
}

int train(const ExperimentInputs &in, bool resume) {
  TrainRun run(in);
  open_run(run, resume);
  if (run.start_epoch >= run.cfg.epochs) {
    log_info("the run is already complete (" + std::to_string(run.start_epoch) + " epochs)");
    return 0;
  }
  run.hardware = plan_hardware(run);
  if (run.cfg.sync_check_every > 0)
    check_in_sync(run.workers, sync_probe(run), run.train_batches,
                  run.start_epoch > 0 ? "after the resume" : "at the start");
  run.t0 = Clock::now();
  Profile prof;
  try {
    run_epochs(run, prof);
  } catch (const Interrupted &) {
    run.progress.clear();
    if (run.workers.writes()) log_info("train: stopped before its end; " + resume_hint(run, "continue it with "));
    throw;
  }
  if (run.workers.writes() && in.profile) print_profile(prof);
  if (run.hardware.at_end) evaluate_hardware_at_end(run);
  log_info("train: done, results in '" + run.run_dir + "'");
  return 0;
}

}  // namespace

int run_train(const ExperimentInputs &in, bool resume) {
  return exit_code_of("train", in.host, [&] { return train(in, resume); });
}

}  // namespace aacher::host
