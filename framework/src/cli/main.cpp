// The `aacher` CLI: parses the command line and hands each subcommand over. Exit codes: 0 success, 2 usage or
// config error, 1 runtime failure (a plugin that fails, a failed check, a run that breaks), 128 + the signal when
// SIGINT/SIGTERM stopped train, eval or render.
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/plugins_command.hpp"
#include "cli/run_commands.hpp"
#include "common/config_error.hpp"
#include "common/layout.hpp"
#include "common/log.hpp"
#include "sweep/report.hpp"
#include "sweep/sweep.hpp"

using namespace aacher::host;

namespace {

// Every subcommand and the values its options fill.
struct Cli {
  bool verbose = false, use_mpi = false;
  CLI::App *plugins = nullptr, *check = nullptr, *train = nullptr, *eval = nullptr, *sweep = nullptr,
           *report = nullptr, *render = nullptr;
  bool json = false;
  std::string check_file, check_id;
  std::vector<std::string> check_sets;
  unsigned check_timeout_s = 120;
  RunOptions run;
  SweepOptions sweep_options;
  ReportOptions report_options;
  bool no_plots = false, sweep_status = false;
  RenderOptions render_options;
  std::string render_size = "480x480";
};

void add_global_options(CLI::App &app, Cli &c) {
  app.set_version_flag("--version", "aacher " AACHER_VERSION " (plugin ABI " + std::to_string(AACHER_ABI_MAJOR) + "." +
                                        std::to_string(AACHER_ABI_MINOR) + "." + std::to_string(AACHER_ABI_PATCH) + ")");
  app.add_flag("-v,--verbose", c.verbose, "show debug log lines");
  app.add_flag("--mpi", c.use_mpi,
               "train/eval as one worker of an MPI job even when no MPI launcher is detected (under mpirun this "
               "is automatic)");
  app.require_subcommand(1);
  app.fallthrough();  // -v works after the subcommand too
  app.failure_message([](const CLI::App *, const CLI::Error &e) {
    return std::string("aacher: error: ") + e.what() + " (see --help)\n";
  });
  std::string dirs;
  for (const std::string &d : layout().plugin_dirs) dirs += (dirs.empty() ? "" : " and ") + d;
  app.footer("Plugins are searched in AACHER_PLUGIN_PATH (colon-separated folders or files), then " + dirs +
             ".\nExit status: 0 success, 1 runtime failure or failed check, 2 usage or config error, 128 + the "
             "signal when SIGINT/SIGTERM stopped train, eval or render.");
}

void add_plugin_commands(CLI::App &app, Cli &c) {
  c.plugins = app.add_subcommand("plugins", "list the plugin libraries found, their descriptors and schemas");
  c.plugins->add_flag("--json", c.json, "print JSON instead of text");
  c.check = app.add_subcommand("check-plugin", "run the conformance checks on a plugin library");
  c.check->add_option("FILE", c.check_file, "the plugin library (.so), or a folder: every .so in it")
      ->required()
      ->type_name("FILE");
  c.check->add_option("--id", c.check_id, "check only this descriptor")->type_name("ID");
  c.check->add_option("--set", c.check_sets, "create instances with this setting changed (repeatable), e.g. max_steps=20")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  c.check
      ->add_option("--timeout", c.check_timeout_s, "seconds one descriptor's checks may take before they count as a hang")
      ->type_name("S")
      ->check(CLI::Range(1u, 86400u))
      ->default_str("120");
}

void add_run_commands(CLI::App &app, Cli &c) {
  RunOptions &ro = c.run;
  auto add_sets = [&ro](CLI::App *sub) {
    sub->add_option("--set", ro.sets, "override a setting: section.key=value (repeatable), e.g. agent.actors=10")
        ->type_name("SECTION.KEY=VALUE")
        ->allow_extra_args(false)  // one value per --set, so CONFIG after it stays positional
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  };
  c.train = app.add_subcommand("train", "train an agent on an env as the config says");
  c.train->add_option("CONFIG", ro.config, "the experiment config (YAML)")->type_name("CONFIG");
  add_sets(c.train);
  CLI::Option *resume =
      c.train
          ->add_option("--resume", ro.resume,
                       "continue the run in RUN_DIR from its last complete epoch (uses RUN_DIR/config.yaml)")
          ->type_name("RUN_DIR");
  c.train->add_option("--run-dir", ro.run_dir, "write the results here instead of the config's run_dir")->type_name("DIR");
  c.train->add_option("--threads", ro.threads, "worker threads (sets train.agent_threads and train.rollout_threads)")
      ->type_name("N")
      ->check(CLI::Range(1, 256));
  c.train->add_flag("--overwrite", ro.overwrite,
                    "start afresh in a run folder that holds an unfinished run, deleting its checkpoints "
                    "(without it such a folder is refused: --resume continues it)")
      ->excludes(resume);
  c.train->add_flag("--profile", ro.profile, "print where the run's time went at the end (act, env steps, store, train, checkpoints)");
  c.eval = app.add_subcommand("eval", "run test episodes with a saved agent and print the metrics");
  c.eval->add_option("CONFIG", ro.config, "the experiment config (YAML), e.g. RUN_DIR/config.yaml")
      ->required()
      ->type_name("CONFIG");
  c.eval->add_option("--checkpoint", ro.checkpoint, "the agent checkpoint to load")->required()->type_name("PATH");
  add_sets(c.eval);
}

void add_sweep_commands(CLI::App &app, Cli &c) {
  SweepOptions &so = c.sweep_options;
  c.sweep = app.add_subcommand("sweep", "run a grid of configs x settings x seeds, each an `aacher train` process");
  c.sweep->add_option("SWEEP", so.file, "the sweep file (YAML), e.g. configs/sweeps/paper_table1.yaml")->required();
  c.sweep->add_option("-j,--jobs", so.jobs, "runs at a time")->check(CLI::Range(1, 1024));
  c.sweep->add_option("--seeds", so.seeds, "run N seeds (the file's first N) instead of the file's")
      ->check(CLI::Range(1, 1000000));
  c.sweep->add_option("--settings", so.settings, "run only these settings (comma-separated names from the file)")
      ->delimiter(',')
      ->type_name("NAMES");
  c.sweep->add_option("--bases", so.bases, "run only these bases (comma-separated folder names)")
      ->delimiter(',')
      ->type_name("NAMES");
  c.sweep->add_option("--out", so.out_dir, "put the runs here instead of the file's out_dir");
  c.sweep->add_flag("--dry-run", so.dry_run,
                    "print each run's action (start, resume, skip) and command, or with --slurm the batch script; "
                    "start nothing");
  c.sweep->add_flag("--status", c.sweep_status, "print each run's state (done, running, failed, pending); start nothing")
      ->excludes("--dry-run");
  SlurmOptions &sl = so.slurm;
  CLI::Option *slurm = c.sweep->add_flag("--slurm", sl.enabled,
                                         "submit the runs that are not done as one Slurm job array, one task per run");
  slurm->excludes("--status");
  c.sweep->add_option("--partition", sl.partition, "the Slurm partition")->needs(slurm)->type_name("P");
  c.sweep->add_option("--time", sl.time, "each task's time limit, e.g. 2:00:00")->needs(slurm)->type_name("T");
  c.sweep->add_option("--cpus-per-run", sl.cpus_per_run, "CPUs per run (per rank with `ranks:`)")
      ->needs(slurm)
      ->check(CLI::Range(1, 4096))
      ->type_name("N");
  c.sweep->add_option("--sbatch-arg", sl.sbatch_args, "one more sbatch option for the array (repeatable), e.g. --sbatch-arg=--account=abc")
      ->needs(slurm)
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
      ->type_name("ARG");
  c.sweep->add_flag("--requeue", sl.requeue, "let Slurm requeue a preempted task (it resumes from its checkpoint)")
      ->needs(slurm);
  ReportOptions &rep = c.report_options;
  c.report = app.add_subcommand("report", "aggregate a run or sweep folder: summary.csv, summary.md, PNG plots");
  c.report->add_option("DIR", rep.dir, "a run folder or a sweep folder")->required();
  c.report->add_option("--epoch", rep.epoch, "the table's epoch, counted from 0 as in progress.csv (default: the last)")
      ->check(CLI::NonNegativeNumber);
  c.report->add_option("--out", rep.out_dir, "write the files here instead of into DIR");
  c.report->add_option("--reference", rep.reference,
                       "a reference table to show beside the cells (default: the one the sweep names)")
      ->type_name("FILE");
  c.report->add_option("--reach", rep.reach,
                       "success rates, comma-separated: for each, a table of the episodes and wall time to each "
                       "cell's first test success at or above it")
      ->delimiter(',')
      ->type_name("RATES")
      ->capture_default_str();
  c.report->add_option("--window", rep.windows,
                       "spans of epochs (from 0), comma-separated: for each, a table of test success averaged over "
                       "it, per seed, e.g. 15-24 or 0-9,10-19")
      ->delimiter(',')
      ->type_name("FIRST-LAST,...");
  c.report->add_option("--budgets", rep.budgets,
                       "numbers of training episodes, comma-separated: for each, a table of test success after that "
                       "many (each seed at its first epoch with as many or more), e.g. 750,2500,5000")
      ->delimiter(',')
      ->type_name("EPISODES");
  c.report->add_option("--minutes", rep.minutes,
                       "numbers of minutes, comma-separated: for each, a table of test success after that much time "
                       "(each seed's last test by then, over the seeds that ran that long), e.g. 30,60")
      ->delimiter(',')
      ->type_name("MINUTES");
  c.report->add_option("--time", rep.time,
                       "the time of --minutes, --reach and the plots: wall (time/total_s) or sim (each epoch's time "
                       "normalised by its simulator's speed: docs/sweeps.md)")
      ->check(CLI::IsMember({"wall", "sim"}))
      ->capture_default_str();
  c.report->add_option("--baseline", rep.baseline,
                       "a setting: beside each cell's update time, its ratio to this setting's in the same env")
      ->type_name("SETTING");
  c.report->add_flag("--per-env", rep.per_env,
                     "also, per env, a table with a column per setting and a row per measure");
  c.report->add_flag("--per-run", rep.per_run,
                     "also a table with a row per run: its windows, best epoch, first epoch at each rate, times, "
                     "machine");
  c.report->add_flag("--per-epoch", rep.per_epoch,
                     "also, per metric, a table with a row per run and a column per epoch");
  c.report->add_flag("--no-plots", c.no_plots, "write the tables only (no gnuplot needed)");
}

void add_render_command(CLI::App &app, Cli &c) {
  RenderOptions &ro = c.render_options;
  c.render = app.add_subcommand("render", "draw a saved agent's test episodes into a GIF or MP4 (offscreen, via ffmpeg)");
  c.render->add_option("CONFIG", c.run.config, "the experiment config (YAML), e.g. RUN_DIR/config.yaml")
      ->required()
      ->type_name("CONFIG");
  c.render->add_option("--checkpoint", ro.checkpoint, "the agent checkpoint to load (a run folder or a .agent file)")
      ->required()
      ->type_name("RUN");
  c.render->add_option("--out", ro.out, "the video to write: FILE.gif or FILE.mp4")->required()->type_name("FILE");
  c.render->add_option("--episodes", ro.episodes, "test episodes to draw, one after the other")
      ->type_name("N")
      ->check(CLI::Range(1, 1000));
  c.render->add_option("--seed", ro.seed, "base seed of the episodes (default: the config's seed, as eval)")
      ->type_name("S");
  c.render->add_option("--size", c.render_size, "frame size in pixels (default 480x480, Gymnasium's)")->type_name("WxH");
  c.render->add_option("--set", c.run.sets, "override a setting: section.key=value (repeatable)")
      ->type_name("SECTION.KEY=VALUE")
      ->allow_extra_args(false)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

// plugins, check-plugin, sweep, report and render: one process, no MPI.
int run_host_command(Cli &c) {
  try {
    if (*c.plugins) return cmd_plugins(c.json);
    if (*c.check) return cmd_check_plugin(c.check_file, c.check_id, c.check_sets, c.check_timeout_s);
    if (*c.sweep) {
      SweepOptions &so = c.sweep_options;
      if (so.slurm.enabled && c.sweep->count("--jobs")) so.slurm.max_running = so.jobs;
      return c.sweep_status ? sweep_status(so) : so.slurm.enabled ? submit_slurm(so) : run_sweep(so);
    }
    if (*c.render) {
      c.render_options.has_seed = c.render->count("--seed") > 0;
      return run_render_command(c.run, c.render_size, c.render_options);
    }
    c.report_options.plots = !c.no_plots;
    return run_report(c.report_options);
  } catch (const ConfigError &e) {
    std::fprintf(stderr, "aacher: error: %s\n", e.what());
    return 2;
  } catch (const std::exception &e) {
    std::fprintf(stderr, "aacher: error: %s\n", e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char **argv) {
  CLI::App app{"aacher: goal-conditioned robot RL (DDPG+HER, AACHER) with env and agent plugins"};
  Cli c;
  add_global_options(app, c);
  add_plugin_commands(app, c);
  add_run_commands(app, c);
  add_sweep_commands(app, c);
  add_render_command(app, c);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    const int rc = app.exit(e);  // prints help, the version, or the usage error
    return rc == 0 ? 0 : 2;
  }
  init_logging(c.verbose);
  if (*c.train || *c.eval) return run_command(bool(*c.train), c.run, c.use_mpi);
  if (*c.plugins || *c.check || *c.sweep || *c.report || *c.render) return run_host_command(c);
  return 2;
}
