// The overlapped schedule's parts (train.schedule: overlapped): the agent's policy snapshot, checked once, and
// two pieces of work run at once, each on its own thread. Internal to run/.
#pragma once

#include <functional>
#include <string>

#include "aacher/aacher.h"
#include "run/train_config.hpp"
#include "run/workers.hpp"

namespace aacher::host {

// The agent's AACHER_POLICY_SNAPSHOT_EXTENSION table. Throws ConfigError naming the setting when the schedule
// cannot run: an agent without the extension, several MPI workers (their collective calls must stay in one
// order on one thread) or a hardware share (one arm, driven from the main thread).
const aacher_policy_snapshot &policy_snapshot(aacher_agent &agent, const std::string &agent_id, const Workers &w,
                                              bool hardware_share);

// "agent snapshot CALL() failed: <the table's last_error(), or (no message)>".
std::string snapshot_error(const aacher_agent &agent, const char *call);

// Runs `rollout` on a thread of its own while this thread runs `train`; returns when both are done. If either
// throws, the first exception is rethrown after both ended (train's when both did).
void beside(const std::function<void()> &rollout, const std::function<void()> &train);

}  // namespace aacher::host
