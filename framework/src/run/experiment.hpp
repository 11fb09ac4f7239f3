// One run, as the CLI hands it over: the inputs (resolved config, env and agent makers) and the entry points,
// `aacher train` (train.cpp: the epoch loop), `aacher eval` (eval.cpp) and `aacher render` (render.cpp).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "aacher/aacher.h"
#include "run/train_config.hpp"

namespace aacher::host {

// Creates one env / agent instance from the resolved config, or returns NULL with `error` set.
using EnvMaker = std::function<aacher_env *(std::string &error)>;
using AgentMaker = std::function<aacher_agent *(std::string &error)>;

// The config's optional `hardware:` section (config/config.hpp): a second env with the main env's spaces, e.g.
// the AUBO bridge. env_id empty: none.
struct HardwareInputs {
  std::string env_id;
  std::string plugin;              // its plugin's name, for messages
  EnvMaker make_env;
  std::string evaluate = "never";  // each_epoch | end | never: noise-free test episodes on it
  int64_t test_episodes = 0;
  double share = 0.0;              // fraction of each cycle's training episodes collected on it
  int64_t max_failed_episodes = 3; // its episodes whose reset or step fails are skipped, this many per process
};

struct ExperimentInputs {
  std::string run_dir;            // results folder (created if missing)
  std::string resolved_yaml;      // the fully resolved config, written to run_dir/config.yaml
  uint64_t seed = 0;              // base seed
  const aacher_settings *train;   // resolved against train_params()
  std::string env_id, agent_id;   // descriptor ids, for logs and checks
  std::string env_plugin;         // the env's plugin name (file stem), for messages; may be empty
  EnvMaker make_env;
  AgentMaker make_agent;
  HardwareInputs hardware;
  const aacher_host *host = nullptr;  // passed to plugins; also the log sink
  bool profile = false;               // train --profile: print the seconds per phase at the end
};

// A run folder must be one of its own: refuses (ConfigError) the file system's root, the home folder, a folder
// whose checkpoints/ is a symbolic link, and an existing folder without a config.yaml that holds other files
// than a run's (README, "Run folders"). An empty folder, a missing one or a run folder is accepted.
void check_run_dir(const std::string &run_dir);

// `aacher train`: runs the whole experiment (or continues it when resume is true: run_dir holds an earlier
// run; continue from its last complete epoch). Returns the process exit code; errors are logged.
int run_train(const ExperimentInputs &in, bool resume);

// `aacher eval`: loads `checkpoint` into a fresh agent, runs the test episodes, prints the metrics.
int run_eval(const ExperimentInputs &in, const std::string &checkpoint);

// What `aacher render` draws and where it writes it.
struct RenderOptions {
  std::string checkpoint;          // as for eval: a run folder, its checkpoints folder or an agent file
  std::string out;                 // FILE.gif or FILE.mp4
  int64_t episodes = 1;
  bool has_seed = false;           // seed instead of the config's seed
  uint64_t seed = 0;
  uint32_t width = 480, height = 480;
};

// `aacher render`: loads `checkpoint` into a fresh agent and writes its noise-free test episodes (the seeds of
// eval's first episodes) as a video, one frame after each reset and step, drawn by the env's render extension.
int run_render(const ExperimentInputs &in, const RenderOptions &o);

}  // namespace aacher::host
