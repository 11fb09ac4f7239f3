#include "cli/run_commands.hpp"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "aacher/render.h"
#include "common/config_error.hpp"
#include "common/log.hpp"
#include "config/config.hpp"
#include "mpi_session.hpp"
#include "plugins/plugin_host.hpp"
#include "run/experiment.hpp"
#include "run/interrupt.hpp"
#include "sweep/sweep.hpp"

namespace fs = std::filesystem;

namespace aacher::host {
namespace {

// A YAML double-quoted scalar, so a path with ':' or '#' survives --set parsing.
std::string yaml_quote(const std::string &s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

bool has_key(const std::vector<aacher_param> &schema, const char *key) {
  for (const aacher_param &p : schema)
    if (std::string(key) == p.key) return true;
  return false;
}

ExperimentInputs make_inputs(const ResolvedConfig &rc, const PluginHost &ph) {
  ExperimentInputs in;
  in.run_dir = rc.run_dir;
  in.resolved_yaml = rc.yaml;
  in.seed = rc.seed;
  in.train = rc.train.view();
  in.env_id = rc.env.id;
  in.agent_id = rc.agent.id;
  in.env_plugin = plugin_name(rc.env.library->path);
  in.host = ph.host();
  // The plugin's own message, prefixed with what failed and where it came from.
  in.make_env = [&rc, &ph](std::string &error) -> aacher_env * {
    void *made = ph.create(*rc.env.library, rc.env.desc, rc.env.settings.view(), error);
    if (!made) error = "env plugin " + rc.env.library->path + ": " + error;
    return static_cast<aacher_env *>(made);
  };
  in.make_agent = [&rc, &ph](std::string &error) -> aacher_agent * {
    void *made = ph.create(*rc.agent.library, rc.agent.desc, rc.agent.settings.view(), error);
    if (!made) error = "agent plugin " + rc.agent.library->path + ": " + error;
    return static_cast<aacher_agent *>(made);
  };
  if (rc.has_hardware) {
    in.hardware.env_id = rc.hardware_env.id;
    in.hardware.plugin = plugin_name(rc.hardware_env.library->path);
    in.hardware.make_env = [&rc, &ph](std::string &error) -> aacher_env * {
      void *made = ph.create(*rc.hardware_env.library, rc.hardware_env.desc, rc.hardware_env.settings.view(), error);
      if (!made) error = "hardware env plugin " + rc.hardware_env.library->path + ": " + error;
      return static_cast<aacher_env *>(made);
    };
    in.hardware.evaluate = rc.hardware.find("evaluate")->s;
    in.hardware.test_episodes = rc.hardware.find("test_episodes")->i;
    in.hardware.share = rc.hardware.find("share")->f;
    in.hardware.max_failed_episodes = rc.hardware.find("max_failed_episodes")->i;
  }
  return in;
}

int cmd_train(const RunOptions &o) {
  std::string path = o.config;
  if (!o.resume.empty()) {
    if (!fs::is_directory(o.resume)) throw ConfigError("--resume " + o.resume + ": no such run folder");
    path = (fs::path(o.resume) / "config.yaml").string();
    if (!fs::exists(path)) throw ConfigError("--resume " + o.resume + ": it has no config.yaml (not a run folder?)");
    if (!o.config.empty()) log_warn("--resume given: using " + path + " instead of " + o.config);
  } else if (o.config.empty()) {
    throw ConfigError("train: give a CONFIG file (or --resume RUN_DIR)");
  }
  std::vector<std::string> sets = o.sets;
  if (!o.resume.empty()) sets.push_back("run_dir=" + yaml_quote(o.resume));
  if (!o.run_dir.empty()) {
    if (!o.resume.empty()) throw ConfigError("--run-dir and --resume cannot be combined: --resume names the run folder");
    sets.push_back("run_dir=" + yaml_quote(o.run_dir));
  }
  const std::vector<aacher_param> &schema = train_params();
  if (o.threads > 0) {
    for (const char *key : {"agent_threads", "rollout_threads"})
      if (has_key(schema, key)) sets.push_back(std::string("train.") + key + "=" + std::to_string(o.threads));
  }
  PluginHost ph;
  ph.load_all(default_search_path());
  const ResolvedConfig rc = load_config(path, sets, ph, schema);
  log_debug("resolved config:\n" + rc.yaml);
  check_run_dir(rc.run_dir);  // before it is read: a folder of other files, or a link for checkpoints/, is refused
  // A fresh start deletes the folder's checkpoints: never those of a run that --resume could still continue.
  if (o.resume.empty() && !o.overwrite && run_state(rc.run_dir) == RunState::resume) {
    const RunEpochs e = run_epochs(rc.run_dir);
    throw ConfigError("run folder '" + rc.run_dir + "' holds an unfinished run (" + std::to_string(e.done) + " of " +
                      std::to_string(e.total) + " epochs, with a checkpoint): continue it with `aacher train --resume " +
                      rc.run_dir + "`, or give --overwrite to start it again from epoch 0");
  }
  ExperimentInputs in = make_inputs(rc, ph);
  in.profile = o.profile;
  return run_train(in, !o.resume.empty());
}

int cmd_eval(const RunOptions &o) {
  PluginHost ph;
  ph.load_all(default_search_path());
  const ResolvedConfig rc = load_config(o.config, o.sets, ph, train_params());
  return run_eval(make_inputs(rc, ph), o.checkpoint);
}

// "640x480" -> 640, 480, each 1..AACHER_RENDER_MAX_SIZE.
void parse_size(const std::string &text, uint32_t &width, uint32_t &height) {
  unsigned long w = 0, h = 0;
  char x = 0, rest = 0;
  if (std::sscanf(text.c_str(), "%lu%c%lu%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 1 || h < 1 ||
      w > AACHER_RENDER_MAX_SIZE || h > AACHER_RENDER_MAX_SIZE)
    throw ConfigError("--size " + text + ": give WIDTHxHEIGHT in pixels, e.g. 480x480, each 1.." +
                      std::to_string(AACHER_RENDER_MAX_SIZE));
  width = static_cast<uint32_t>(w);
  height = static_cast<uint32_t>(h);
}

}  // namespace

int run_render_command(const RunOptions &o, const std::string &size, RenderOptions r) {
  install_stop_handlers();
  parse_size(size, r.width, r.height);
  PluginHost ph;
  ph.load_all(default_search_path());
  const ResolvedConfig rc = load_config(o.config, o.sets, ph, train_params());
  return run_render(make_inputs(rc, ph), r);
}

int run_command(bool train, const RunOptions &o, bool use_mpi) {
  // Under mpirun (or --mpi) this process is one worker: MPI comes up before any plugin is loaded, so agents
  // find the collective, and a failure on one rank ends the whole job (the others may be waiting in a
  // collective call and would hang).
  std::unique_ptr<MpiSession> mpi;
  if (const std::string why = mpi_launch_reason(use_mpi); !why.empty()) {
    try {
      mpi = std::make_unique<MpiSession>(mpi_library_path(), why);
    } catch (const std::exception &e) {
      std::fprintf(stderr, "aacher: error: %s\n", e.what());
      return 1;
    }
  }
  install_stop_handlers();  // after MPI's start, so its handlers do not replace these
  const std::string who = mpi && mpi->size() > 1
                              ? "rank " + std::to_string(mpi->rank()) + " of " + std::to_string(mpi->size()) + ": "
                              : "";
  int rc = 0;
  try {
    rc = train ? cmd_train(o) : cmd_eval(o);
  } catch (const ConfigError &e) {
    std::fprintf(stderr, "aacher: %serror: %s\n", who.c_str(), e.what());
    rc = 2;
  } catch (const std::exception &e) {
    std::fprintf(stderr, "aacher: %serror: %s\n", who.c_str(), e.what());
    rc = 1;
  }
  // The other ranks may wait in a collective call for this one: MPI_Abort ends them (a checkpoint is committed
  // only once every rank's file is in place, so an abort leaves the last complete one).
  if (rc != 0 && mpi && mpi->size() > 1) {
    const std::string why = stop_signal() != 0 && rc == 128 + stop_signal() ? "stopped by " + signal_name(stop_signal())
                                                                            : "failed";
    std::fprintf(stderr, "aacher: %s%s (exit status %d): stopping every rank of the job (MPI_Abort)\n", who.c_str(),
                 why.c_str(), rc);
    std::fflush(stderr);
    mpi->abort(rc);
  }
  return rc;  // ~MpiSession finalises MPI
}

}  // namespace aacher::host
