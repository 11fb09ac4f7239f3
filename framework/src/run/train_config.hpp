// The config's `train:` section: its schema (the host's own descriptor, with the paper's schedule as defaults)
// and the values the loop reads from it.
#pragma once

#include <cstdint>
#include <vector>

#include "aacher/aacher.h"

namespace aacher::host {

// The schema of the config's `train:` section.
const std::vector<aacher_param> &train_params();

struct TrainConfig {
  int64_t epochs, cycles, episodes_per_cycle, batches_per_cycle, test_episodes, rollout_threads, agent_threads;
  bool save_replay;
  int64_t checkpoint_every;
  int64_t sync_check_every;
  bool overlapped;  // schedule: overlapped (rollouts of the next cycle beside train())
};

// The values of resolved `train:` settings; a key that is absent takes its schema default (the CLI always fills
// every key; a caller building ExperimentInputs by hand may not). Throws std::runtime_error for a wrong type.
TrainConfig read_train_config(const aacher_settings *s);

}  // namespace aacher::host
