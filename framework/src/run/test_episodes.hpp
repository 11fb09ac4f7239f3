// Noise-free test episodes in batches of the env instances, and what they measure (success, Q, reward).
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <string>

#include "common/clock.hpp"
#include "run/progress.hpp"
#include "run/rollout.hpp"

namespace aacher::host {

struct TestResult {
  double success_rate = NAN;  // mean over all test episodes of the last step's success
  double mean_q = NAN;        // mean over all test steps of act()'s q at the mean action
  double reward = NAN;        // mean over all test episodes of the summed step rewards
  int64_t episodes = 0, steps = 0;
};

// `count` noise-free episodes in batches of envs.size(); seed_of(j) seeds episode j. The rollout time is added to
// rollout_s; `label` prefixes the terminal progress line. With `skip_failed` (a hardware env), a batch whose env
// fails, and each episode that a fault ended (fault_of()), is handed to it (it may throw) and left out of the
// result; without it the EnvFailure propagates and faults count as episodes.
TestResult run_tests(EnvBatch &envs, aacher_agent &agent, int64_t count, const std::function<uint64_t(int64_t)> &seed_of,
                     TerminalProgress &progress, const std::string &label, double &rollout_s,
                     const std::function<void(const EnvFailure &)> &skip_failed = {});

}  // namespace aacher::host
