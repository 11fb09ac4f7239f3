// What one train or eval run holds: the env instances (and the hardware env's one), the reward function and the
// agent, created from the inputs and set up with the env's spaces.
#pragma once

#include <memory>
#include <stdexcept>

#include "common/config_error.hpp"
#include "common/log.hpp"

#include "run/experiment.hpp"
#include "run/interrupt.hpp"
#include "run/rollout.hpp"
#include "run/train_config.hpp"
#include "run/workers.hpp"

namespace aacher::host {

// Destroyed agent first (it holds the reward), then the reward, then the envs.
struct Session {
  std::unique_ptr<EnvBatch> envs;      // episodes_per_cycle instances of the main env
  std::unique_ptr<EnvBatch> hardware;  // the hardware section's one instance (one arm), or null
  aacher_goal_reward *reward = nullptr;
  aacher_agent *agent = nullptr;
  ~Session() {
    if (agent) agent->destroy(agent);
    if (reward) reward->destroy(reward);
  }
};

// Creates the instances, the reward and the agent and calls the agent's setup(). Throws std::runtime_error with
// the plugin's message, or ConfigError when the hardware env's spaces differ from the main env's or a hardware
// section runs under MPI.
void start_session(const ExperimentInputs &in, const TrainConfig &cfg, const Workers &w, Session &s);

// The env's reward function (its goal extension's create_reward()), checked against the layout's goal size.
// Throws std::runtime_error naming the env.
aacher_goal_reward *make_reward(aacher_env &env, const GoalLayout &layout, const std::string &env_id);

// Calls agent.setup() with the env's spaces, the reward function, the agent seed that worker `rank` of a run with
// base seed `seed` uses, and `threads`. Throws std::runtime_error with the agent's message.
void setup_agent(aacher_agent &agent, const GoalLayout &layout, const aacher_goal_reward *reward,
                 const std::string &env_id, uint64_t seed, uint32_t rank, uint32_t threads);

// start_session() with the agent of `checkpoint` loaded: a run folder, its checkpoints folder or an agent file,
// which must be for the config's env and agent (when its host state says). Returns the agent file's path.
std::string load_agent(const ExperimentInputs &in, const TrainConfig &cfg, const std::string &checkpoint, Session &s);

// `command` (train, eval or render) as an exit code: 0, 2 for a ConfigError (e.g. a hardware env whose spaces differ:
// the config's fault), 128 + the signal when SIGINT/SIGTERM stopped it, 1 for any other error; errors are logged
// with the worker's rank under MPI.
template <class F>
int exit_code_of(const char *command, const aacher_host *host, F &&run) {
  try {
    return run();
  } catch (const Interrupted &e) {
    log_warn(workers_of(host).prefix() + command + ": " + e.what() + " (exit status " +
             std::to_string(128 + e.signal()) + ")");
    return 128 + e.signal();
  } catch (const ConfigError &e) {
    log_error(workers_of(host).prefix() + command + ": " + e.what());
    return 2;
  } catch (const std::exception &e) {
    log_error(workers_of(host).prefix() + command + ": " + e.what());
    return 1;
  }
}

}  // namespace aacher::host
