#include "run/test_episodes.hpp"

#include <algorithm>
#include <vector>

namespace aacher::host {

TestResult run_tests(EnvBatch &envs, aacher_agent &agent, int64_t count, const std::function<uint64_t(int64_t)> &seed_of,
                     TerminalProgress &progress, const std::string &label, double &rollout_s,
                     const std::function<void(const EnvFailure &)> &skip_failed) {
  TestResult r;
  const int64_t batch = envs.size();
  const int64_t batches = (count + batch - 1) / batch;
  double success = 0, q = 0, reward = 0;
  std::vector<Episode> eps;
  for (int64_t b = 0; b < batches; ++b) {
    progress.show(label + " | test batch " + std::to_string(b + 1) + "/" + std::to_string(batches));
    std::vector<uint64_t> seeds;
    for (int64_t j = b * batch; j < std::min(count, (b + 1) * batch); ++j) seeds.push_back(seed_of(j));
    const auto t0 = Clock::now();
    try {
      envs.run(agent, seeds, false, true, eps);
    } catch (const EnvFailure &e) {
      if (!skip_failed) throw;
      skip_failed(e);
      continue;
    }
    rollout_s += seconds_since(t0);
    for (size_t k = 0; k < eps.size(); ++k) {
      const Episode &e = eps[k];
      if (skip_failed) {  // a hardware env's episode ended by a fault is a failed one
        if (const std::optional<EnvFailure> fault = fault_of(envs, eps, k)) {
          skip_failed(*fault);
          continue;
        }
      }
      success += e.success ? 1 : 0;
      q += e.q_sum;
      reward += e.reward_sum;
      r.steps += e.steps;
      ++r.episodes;
    }
  }
  if (r.episodes > 0) r.success_rate = success / static_cast<double>(r.episodes);
  if (r.episodes > 0) r.reward = reward / static_cast<double>(r.episodes);
  if (r.steps > 0) r.mean_q = q / static_cast<double>(r.steps);
  return r;
}

}  // namespace aacher::host
