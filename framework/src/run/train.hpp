// The training loop's state, shared by its steps: train.cpp runs the epochs, run_folder.cpp opens, resumes and
// checkpoints the run folder. Internal to run/.
#pragma once

#include <string>
#include <vector>

#include "run/experiment.hpp"
#include "run/progress.hpp"
#include "run/session.hpp"
#include "run/test_episodes.hpp"

namespace aacher::host {

// How the hardware section takes part in each cycle and epoch (train.cpp, plan_hardware()).
struct HardwarePlan {
  int64_t train_episodes = 0;  // exploring episodes per cycle on the hardware env
  int64_t sim_episodes = 0;    // and on the sim instances (episodes_per_cycle - train_episodes)
  bool each_epoch = false;     // test episodes on it after each epoch
  bool at_end = false;         // or once after the last
};

struct TrainRun {
  explicit TrainRun(const ExperimentInputs &in)
      : inputs(in), cfg(read_train_config(in.train)), workers(workers_of(in.host)), run_dir(in.run_dir) {}

  const ExperimentInputs &inputs;
  const TrainConfig cfg;
  const Workers workers;
  const std::string run_dir;
  Session session;
  ProgressCsv csv;
  HardwarePlan hardware;
  int64_t start_epoch = 0;     // the first epoch to run (after a resume: the checkpoint's + 1)
  int64_t train_episodes = 0;  // this worker's exploring episodes so far
  int64_t train_batches = 0;   // training batches so far
  double total_before = 0;     // time/total_s at the checkpoint the run continues from
  int64_t hw_failed = 0;       // hardware episodes skipped because their env failed (this process)
  Clock::time_point t0;        // when the epochs started
  std::vector<Episode> eps, hw_eps;  // the last cycle's episodes (the sync check probes their states)
  std::vector<Episode> next_eps;     // schedule overlapped: the next cycle's, collected beside train()
  const aacher_policy_snapshot *snapshot = nullptr;  // schedule overlapped: the agent's snapshot table
  std::vector<aacher_episode> views;
  TerminalProgress progress{workers.writes()};
  double cycle_s = -1;  // the last epoch's wall time per cycle and of its tests, for the progress line's ETA
  double tests_s = -1;  // (-1: no epoch finished yet in this process)
  bool warned_columns = false;
  bool warned_terminal = false;  // the agent cannot take terminal flags (said once)
};

// The sync check's view of the run (workers.hpp).
SyncProbe sync_probe(TrainRun &run);

// Prepares the run folder and the session, after check_run_dir(): a fresh start (config.yaml, an empty progress.csv, no checkpoints) or,
// with `resume` and a complete checkpoint, the agent, counters and progress.csv rows of its epoch. Logs the plan.
void open_run(TrainRun &run, bool resume);

// Saves every worker's agent file and, when all are in place, commits epoch `epoch`'s checkpoint (rank 0).
void save_epoch(TrainRun &run, int64_t epoch, double total_s);

}  // namespace aacher::host
