// `aacher train`, `aacher eval` and `aacher render`: the config resolved against the loaded plugins and handed to
// the run (run/experiment.hpp); train and eval as one worker of an MPI job when launched by mpirun.
#pragma once

#include <string>
#include <vector>

#include "run/experiment.hpp"

namespace aacher::host {

struct RunOptions {
  std::string config;                // CONFIG
  std::string resume;                // train --resume RUN_DIR
  std::string run_dir;               // train --run-dir DIR
  std::string checkpoint;            // eval --checkpoint PATH
  std::vector<std::string> sets;     // every --set
  int threads = 0;                   // train --threads N (0: the config's)
  bool profile = false;              // train --profile
  bool overwrite = false;            // train --overwrite
};

// Runs train (or eval) and returns the exit code: 0, 1 for a runtime failure, 2 for a config error. Under mpirun
// (or with use_mpi) MPI comes up before any plugin is loaded, so agents find the collective, and a failure on one
// rank ends the whole job (the others may be waiting in a collective call and would hang).
int run_command(bool train, const RunOptions &o, bool use_mpi);

// `aacher render`: one process (never an MPI worker). `size` is the --size text, "WIDTHxHEIGHT". Returns the exit
// code of the render; throws ConfigError for a bad --size or config, std::exception for other failures.
int run_render_command(const RunOptions &o, const std::string &size, RenderOptions r);

}  // namespace aacher::host
