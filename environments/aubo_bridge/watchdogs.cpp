#include "watchdogs.hpp"

#include <algorithm>
#include <string>

namespace aacher::bridge {

namespace {

// The named variable the controller's watchdog watches (RegisterControl), and its actions.
const char *const kWatchdogKey = "aacher_bridge_alive";
constexpr int kWatchdogNone = 0, kWatchdogStop = 2;

}  // namespace

void Watchdogs::arm() {
  if (c_.dry_run || c_.controller_watchdog_s <= 0) return;
  try {
    ctl_.set_watchdog(kWatchdogKey, c_.controller_watchdog_s, kWatchdogStop);
  } catch (const RemoteError &e) {
    throw RemoteError(std::string(e.what()) + " (setting 'controller_watchdog_s': 0 turns the watchdog off)");
  }
  feed();
}

// last_feed_ is taken before the request: the controller's timeout starts when the write arrives, not earlier,
// so a step that finds controller_watchdog_s passed since then is sure the watchdog has fired.
void Watchdogs::feed() {
  if (c_.dry_run || c_.controller_watchdog_s <= 0) return;
  const auto sent = Clock::now();
  ctl_.feed_watchdog(kWatchdogKey, ++feeds_);
  last_feed_ = sent;
}

void Watchdogs::disarm() {
  if (c_.dry_run || c_.controller_watchdog_s <= 0) return;
  ctl_.set_watchdog(kWatchdogKey, c_.controller_watchdog_s, kWatchdogNone);
}

void Watchdogs::check_host_idle() const {
  if (c_.dry_run || c_.controller_watchdog_s <= 0) return;
  if (const double idle = std::chrono::duration<double>(Clock::now() - last_feed_).count();
      idle >= c_.controller_watchdog_s)
    throw Fault{"the host did not step for " + fmt(idle) + " s (controller_watchdog_s " +
                fmt(c_.controller_watchdog_s) + "): the controller's watchdog has stopped the arm"};
}

void Watchdogs::connect_stream() {
  if (c_.state_port < 0 || stream_.connected()) return;
  stream_.connect(c_.host, c_.state_port, c_.connect_timeout);
  stream_.pump(std::max(c_.connect_timeout, c_.watchdog_s));
  if (stream_.age_s() > c_.watchdog_s) {
    stream_.close();
    throw RpcError("state stream " + c_.host + ":" + std::to_string(c_.state_port) + ": no sample within " +
                   fmt(std::max(c_.connect_timeout, c_.watchdog_s)) + " s");
  }
}

void Watchdogs::check_stream() {
  if (c_.state_port < 0) return;
  if (!stream_.connected()) throw Fault{"state stream: not connected"};
  pump(0);
  if (const double age = stream_.age_s(); age > c_.watchdog_s) throw stale(age);
}

void Watchdogs::wait_until(Clock::time_point due) {
  if (!stream_.connected()) {
    interrupt_.sleep_until(due);
    return;
  }
  // Samples are timed as they come: each wait ends by the period's end or when the stream turns stale.
  for (double left; (left = std::chrono::duration<double>(due - Clock::now()).count()) > 0;) {
    pump(std::min(left, std::max(0.0, c_.watchdog_s - stream_.age_s()) + 1e-3));
    if (const double age = stream_.age_s(); age > c_.watchdog_s) throw stale(age);
  }
}

void Watchdogs::pump(double wait_s) {
  try {
    stream_.pump(wait_s);
  } catch (const Interrupted &) {
    throw;
  } catch (const RpcError &e) {
    throw Fault{std::string("state stream fault: ") + e.what()};
  }
}

Fault Watchdogs::stale(double age) const {
  return Fault{"state stream stale: no sample for " + fmt(age) + " s (watchdog_s " + fmt(c_.watchdog_s) + ")"};
}

}  // namespace aacher::bridge
