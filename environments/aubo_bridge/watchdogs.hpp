// The two watchdogs an episode runs under. The controller's (RegisterControl, controller_watchdog_s > 0): armed
// with action STOP before anything moves and its variable written once a step, so a host that stops stepping,
// however it stops, has its arm stopped by the controller. The state stream's (state_port): no motion unless a
// sample arrived within watchdog_s, also while a period is waited out.
#pragma once

#include <chrono>
#include <cstdint>

#include "checks.hpp"
#include "controller.hpp"
#include "rpc.hpp"
#include "settings.hpp"

namespace aacher::bridge {

class Watchdogs {
 public:
  using Clock = std::chrono::steady_clock;

  // Not owned; all outlive this.
  Watchdogs(const Config &c, Controller &ctl, StateStream &stream, const Interrupt &interrupt)
      : c_(c), ctl_(ctl), stream_(stream), interrupt_(interrupt) {}

  // The controller's: arm (before anything moves), feed (once a step), disarm (at the episode's end). Throw
  // RpcError; none of them does anything in dry_run or with controller_watchdog_s 0.
  void arm();
  void feed();
  void disarm();
  // Throws Fault when controller_watchdog_s has passed since the last feed: the controller has stopped the arm.
  void check_host_idle() const;

  // The stream's: connects it (when state_port is set and it is not connected) and waits for its first sample
  // (RpcError); throws Fault when it is not connected or its last sample is older than watchdog_s.
  void connect_stream();
  void check_stream();
  // Until `due`: reading the stream with one (throws Fault as soon as it has been silent for watchdog_s, not only
  // at the next step), else sleeping. Both end early when the host interrupts (Interrupted).
  void wait_until(Clock::time_point due);

 private:
  void pump(double wait_s);
  Fault stale(double age) const;

  const Config &c_;
  Controller &ctl_;
  StateStream &stream_;
  const Interrupt &interrupt_;
  int64_t feeds_ = 0;
  Clock::time_point last_feed_;  // when the controller's variable was last written
};

}  // namespace aacher::bridge
