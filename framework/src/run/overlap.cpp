#include "run/overlap.hpp"

#include <exception>
#include <thread>

#include "common/config_error.hpp"

namespace aacher::host {

const aacher_policy_snapshot &policy_snapshot(aacher_agent &agent, const std::string &agent_id, const Workers &w,
                                              bool hardware_share) {
  if (w.several())
    throw ConfigError("train.schedule: overlapped runs as one process; under MPI use schedule: exact");
  if (hardware_share)
    throw ConfigError("train.schedule: overlapped cannot collect hardware episodes (hardware.share > 0); use "
                      "schedule: exact");
  const auto *ext = static_cast<const aacher_policy_snapshot *>(
      agent.get_extension ? agent.get_extension(&agent, AACHER_POLICY_SNAPSHOT_EXTENSION) : nullptr);
  if (!ext || !ext->take || !ext->act)
    throw ConfigError("train.schedule: overlapped needs the agent's '" AACHER_POLICY_SNAPSHOT_EXTENSION
                      "' extension, which agent '" +
                      agent_id + "' does not offer; use schedule: exact");
  return *ext;
}

std::string snapshot_error(const aacher_agent &agent, const char *call) {
  const auto *ext = static_cast<const aacher_policy_snapshot *>(
      agent.get_extension ? agent.get_extension(&agent, AACHER_POLICY_SNAPSHOT_EXTENSION) : nullptr);
  const char *m = ext && ext->last_error ? ext->last_error(&agent) : nullptr;
  return std::string("agent snapshot ") + call + "() failed: " + (m && *m ? m : "(no message)");
}

void beside(const std::function<void()> &rollout, const std::function<void()> &train) {
  std::exception_ptr rollout_error, train_error;
  std::thread t([&] {
    try {
      rollout();
    } catch (...) {
      rollout_error = std::current_exception();
    }
  });
  try {
    train();
  } catch (...) {
    train_error = std::current_exception();
  }
  t.join();
  if (train_error) std::rethrow_exception(train_error);
  if (rollout_error) std::rethrow_exception(rollout_error);
}

}  // namespace aacher::host
