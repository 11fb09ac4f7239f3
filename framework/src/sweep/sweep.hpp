// `aacher sweep SWEEP.yaml`: base configs x named settings x seeds, each run an `aacher train` process in
// OUT/<base>/<setting>/seed_<S>, --jobs at a time, resumable (plan.cpp, scheduler.cpp; format: docs/sweeps.md).
#pragma once

#include <string>
#include <vector>

namespace aacher::host {

// One `--set key=value` as the child gets it.
struct SweepOverride {
  std::string key;    // "agent.ensemble", "seed"
  std::string value;  // YAML text, e.g. A10C10, 0.5, [1, 2]
};

struct SweepRun {
  std::string base;       // the base config file (absolute)
  std::string base_stem;  // its file stem (or the name the sweep file gives it): the first folder level under OUT
  std::string setting;    // the setting's name: the second level
  long long seed = 0;
  std::string dir;  // OUT/<base stem>/<setting>/seed_<S>
  std::vector<SweepOverride>
      overrides;  // the sweep's common `set:`, then the setting's (seed and run dir not included)
  int ranks = 1;  // `ranks: N` in `set:` or the setting: MPI ranks per run (under srun, with --slurm only)
};

struct SweepPlan {
  std::string file;  // the sweep file
  std::string name;
  std::string out_dir;                // as resolved (relative to the working directory unless absolute)
  std::vector<std::string> settings;  // names in file order
  std::vector<std::string> bases;     // the bases' folder names, in file order
  std::vector<SweepRun> runs;         // base-major, then setting, then seed
  std::string reference;              // the reference table `aacher report` shows (absolute), or ""
};

// Reads and checks a sweep file. seeds > 0 replaces the file's seeds: a count becomes that count, a list is cut
// to its first `seeds` entries. out_dir non-empty replaces the file's out_dir. Throws ConfigError naming the file
// and the field.
SweepPlan load_sweep(const std::string &file, int seeds = 0, const std::string &out_dir = "");

// A run folder's epochs: progress.csv's rows and config.yaml's train.epochs (0 for what cannot be read).
struct RunEpochs {
  size_t done = 0, total = 0;
  bool complete() const { return total > 0 && done >= total; }
};
RunEpochs run_epochs(const std::string &dir);

// What a run folder holds: its progress.csv has every epoch its config.yaml asks for (done), it has a checkpoint
// (resume), or neither (start).
enum class RunState { start, resume, done };
RunState run_state(const std::string &dir);
const char *action_name(RunState s);  // start, resume, skip

// One run as the sweep's ETA sees it.
struct RunClock {
  enum class State { pending, running, finished } state = State::pending;
  RunEpochs at_start, now;  // the run folder's epochs when this sweep started the run, and now
  double seconds = 0;       // running: since it started; finished: its wall time
  double last_epoch_s = 0;  // running: when its latest epoch appeared, in seconds after its start
};

// The seconds left for the pending and running runs, `jobs` at a time: the seconds per epoch timed so far (a
// running run's own, else the mean over the runs) times the epochs left; -1 until an epoch has been timed.
double sweep_eta_s(const std::vector<RunClock> &runs, int jobs);

// The arguments after the binary that start the run (`train BASE --set ... --run-dir DIR`), or resume it
// (`train --resume DIR`).
std::vector<std::string> train_args(const SweepRun &r, RunState state);

// --slurm: the sweep as one Slurm job array (slurm.cpp, docs/sweeps.md).
struct SlurmOptions {
  bool enabled = false;
  std::string partition, time;           // "": the cluster's defaults
  int cpus_per_run = 1;                  // --cpus-per-task of each array task (per rank with `ranks:`)
  std::vector<std::string> sbatch_args;  // more #SBATCH lines, e.g. --account=abc
  bool requeue = false;                  // let Slurm requeue a preempted task (it resumes from its checkpoint)
  int max_running = 0;                   // --jobs: at most this many tasks at once (--array=...%N); 0: no limit
};

struct SweepOptions {
  std::string file;                   // the sweep file
  int jobs = 1;                       // runs at a time
  int seeds = 0;                      // 0: the file's seeds
  std::string out_dir;                // "": the file's out_dir
  std::vector<std::string> settings;  // --settings: only these settings (names as in the file); empty: all
  std::vector<std::string> bases;     // --bases: only these bases (their folder names); empty: all
  std::string aacher_binary;          // "": this process's own executable (/proc/self/exe)
  bool dry_run = false;  // print what would run (with --slurm: the batch script), start nothing, write nothing
  double stop_grace_s = 10;  // after SIGINT/SIGTERM: runs still alive this long get SIGTERM, 3x as long SIGKILL
  SlurmOptions slurm;
};

// The sweep file as `options` select it: load_sweep() with --seeds and --out, then only the runs of the named
// settings and bases. An unknown name is a ConfigError naming the file and the names it has.
SweepPlan load_sweep(const SweepOptions &options);

// Runs the sweep. Returns the exit code: 0 when every run finished, 1 when any failed, 128+signal when stopped
// by SIGINT/SIGTERM (forwarded to the runs, which are then waited for; see stop_grace_s). Throws ConfigError on a
// bad sweep file.
int run_sweep(const SweepOptions &options);

// --slurm: submits the runs that are not done, and not still queued or running from an earlier submission, as
// one job array (`sbatch --array`); records the job in OUT/sweep.json. Returns 0 when submitted (or nothing was
// left to submit), 1 when sbatch fails. Throws ConfigError on a bad sweep file or option.
int submit_slurm(const SweepOptions &options);

// --status: each run's state from its folder, OUT/sweep.json and, for runs submitted to Slurm, squeue and sacct
// where they answer; printed as one line per run and the counts (done, running, failed, pending). Returns 0.
int sweep_status(const SweepOptions &options);

}  // namespace aacher::host
