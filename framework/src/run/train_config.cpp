#include "run/train_config.hpp"

#include <cstring>
#include <stdexcept>
#include <string>

#include "aacher/plugin.hpp"

namespace aacher::host {

namespace {
const char *const kScheduleChoices[] = {"exact", "overlapped"};
}  // namespace

const std::vector<aacher_param> &train_params() {
  using namespace aacher::sdk;
  static const std::vector<aacher_param> params = {
      param_int("epochs", 25, 1, 1000000, "training epochs (each: the cycles, then the test episodes)"),
      param_int("cycles", 15, 1, 1000000, "cycles per epoch (each: rollouts, training batches, one target update)"),
      param_int("episodes_per_cycle", 2, 1, 4096,
                "episodes collected per cycle, stepped in lock step (baselines' rollout_batch_size); also the "
                "number of env instances and the size of a test batch"),
      param_int("batches_per_cycle", 20, 0, 1000000, "training batches (gradient steps) per cycle"),
      param_int("test_episodes", 10, 0, 1000000,
                "noise-free test episodes after each epoch, run in batches of episodes_per_cycle"),
      param_int("rollout_threads", 1, 1, 256, "threads stepping the env instances (results do not depend on it)"),
      param_int("agent_threads", 1, 1, 256, "worker threads the agent may use"),
      param_bool("save_replay", true,
                 "include the replay buffer in checkpoints (without it a resumed run is not identical)"),
      param_int("checkpoint_every", 1, 0, 1000000,
                "save a checkpoint every N epochs and after the last (0: never; --resume then restarts)"),
      param_int("sync_check_every", 100, 0, 1000000000,
                "under MPI: check every N training batches (and at the start and before each checkpoint) that "
                "all workers' agents compute the same actions and Q values; 0: never"),
      param_string("schedule", "exact", kScheduleChoices, 2,
                   "exact: each cycle's episodes are collected with the policy trained up to that cycle (the "
                   "paper's loop); overlapped: the next cycle's episodes are collected on another thread while "
                   "the agent trains, with the policy as it was before this cycle's batches (one cycle older)"),
  };
  return params;
}

namespace {

const aacher_value &train_value(const aacher_settings *s, const char *key, aacher_param_type type) {
  if (s)
    for (uint32_t k = 0; k < s->count; ++k)
      if (std::strcmp(s->items[k].key, key) == 0) {
        if (s->items[k].value.type != type)
          throw std::runtime_error(std::string("train.") + key + " has the wrong type");
        return s->items[k].value;
      }
  for (const aacher_param &p : train_params())
    if (std::strcmp(p.key, key) == 0) return p.default_value;
  throw std::logic_error(std::string("train.") + key + " is not in the schema");
}

}  // namespace

TrainConfig read_train_config(const aacher_settings *s) {
  auto i = [&](const char *key) { return train_value(s, key, AACHER_PARAM_INT).i; };
  TrainConfig c{};
  c.epochs = i("epochs");
  c.cycles = i("cycles");
  c.episodes_per_cycle = i("episodes_per_cycle");
  c.batches_per_cycle = i("batches_per_cycle");
  c.test_episodes = i("test_episodes");
  c.rollout_threads = i("rollout_threads");
  c.agent_threads = i("agent_threads");
  c.save_replay = train_value(s, "save_replay", AACHER_PARAM_BOOL).b != 0;
  c.checkpoint_every = i("checkpoint_every");
  c.sync_check_every = i("sync_check_every");
  c.overlapped = std::strcmp(train_value(s, "schedule", AACHER_PARAM_STRING).s, "overlapped") == 0;
  return c;
}

}  // namespace aacher::host
