#include "controller.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <thread>

#include "arcs.hpp"

namespace aacher::bridge {
namespace arcs = aubo::arcs;
namespace {

using Clock = std::chrono::steady_clock;

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
Clock::duration duration(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

std::string shown(const nlohmann::json &v) { return utf8_prefix(v.dump(), 80); }

// Six finite numbers (a reply of the arm's joints), else RpcError naming `what`.
ArmJoints six_numbers(const nlohmann::json &v, const char *what) {
  if (!v.is_array() || v.size() != aubo::kArmJoints)
    throw RpcError(std::string(what) + ": expected 6 numbers, got " + shown(v));
  ArmJoints q{};
  for (int k = 0; k < aubo::kArmJoints; ++k) {
    if (!v[k].is_number() || !std::isfinite(v[k].get<double>()))
      throw RpcError(std::string(what) + ": element " + std::to_string(k) + " is not a finite number");
    q[k] = v[k].get<double>();
  }
  return q;
}

// A mode reply: the enum's name, as ARCS answers, or its integer value.
int mode_value(const nlohmann::json &v, const std::string &what, bool robot) {
  const int lo = robot ? arcs::kRobotModeFirst : arcs::kSafetyModeFirst;
  const int hi = robot ? arcs::kRobotModeLast : arcs::kSafetyModeLast;
  if (!v.is_string()) return static_cast<int>(integer_in(v, what, lo, hi));
  const auto m = robot ? arcs::robot_mode_value(v.get<std::string>()) : arcs::safety_mode_value(v.get<std::string>());
  if (!m) throw RpcError(what + ": expected a mode name or value, got " + shown(v));
  return *m;
}

}  // namespace

std::string utf8_prefix(const std::string &s, size_t n) {
  if (s.size() <= n) return s;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0) == 0x80) --n;  // s[n] continues a character
  return s.substr(0, n);
}

int64_t integer_in(const nlohmann::json &v, const std::string &what, int64_t lo, int64_t hi) {
  const std::string range = " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (v.is_number_unsigned()) {  // non-negative integers parse as unsigned, up to 2^64 - 1
    const uint64_t u = v.get<uint64_t>();
    if (hi < 0 || u > static_cast<uint64_t>(hi)) throw RpcError(what + ": " + v.dump() + range);
    return static_cast<int64_t>(u);
  }
  if (!v.is_number_integer()) throw RpcError(what + ": expected an integer, got " + shown(v));
  const int64_t x = v.get<int64_t>();
  if (x < lo || x > hi) throw RpcError(what + ": " + v.dump() + range);
  return x;
}

void Controller::connect(const std::string &host, int port, double timeout_s, double request_timeout_s) {
  host_ = host;
  port_ = port;
  peer_ = host + ":" + std::to_string(port);
  request_timeout_ = request_timeout_s;
  rpc_.connect(host, port, timeout_s);
  ask_robot_name();
}

void Controller::attach(int fd, double request_timeout_s) {
  host_.clear();
  port_ = 0;
  peer_ = "socket " + std::to_string(fd);
  request_timeout_ = request_timeout_s;
  rpc_.attach(fd, peer_);
  ask_robot_name();
}

void Controller::ask_robot_name() {
  const nlohmann::json names = rpc_.call("getRobotNames", nlohmann::json::array(), request_timeout_);
  if (!names.is_array() || names.empty() || !names[0].is_string() || names[0].get<std::string>().empty())
    throw RpcError("getRobotNames: expected a list of robot names, got " + shown(names));
  robot_ = names[0].get<std::string>();
}

void Controller::set_budget(double budget_s, const std::string &what) {
  budget_s_ = budget_s;
  budget_what_ = what;
  budget_spent_ = 0;
}

nlohmann::json Controller::call(const char *name, const nlohmann::json &params, double timeout_s) {
  return request(scoped(name), params, timeout_s);
}

nlohmann::json Controller::request(const std::string &method, const nlohmann::json &params, double timeout_s) {
  double t = timeout_s > 0 ? timeout_s : request_timeout_;
  if (budget_s_ < 0) return rpc_.call(method, params, t);
  const std::string over = "step time budget: the controller's requests of one step took longer than " + budget_what_;
  const double left = budget_s_ - budget_spent_;
  if (left <= 0) throw BudgetError(over + ", before " + method);
  const bool bound = left < t;  // the budget, not the request's own deadline, is what ends this wait
  t = std::min(t, left);
  const auto t0 = Clock::now();
  try {
    nlohmann::json r = rpc_.call(method, params, t);
    budget_spent_ += seconds(Clock::now() - t0);
    return r;
  } catch (const RpcTimeout &e) {
    budget_spent_ += seconds(Clock::now() - t0);
    if (bound) throw BudgetError(over + " (" + e.what() + ")");
    throw;
  }
}

ArmJoints Controller::joints() {
  return six_numbers(call("RobotState.getJointPositions", nlohmann::json::array()), "getJointPositions");
}

ArmJoints Controller::max_accelerations() {
  const ArmJoints a =
      six_numbers(call("RobotConfig.getJointMaxAccelerations", nlohmann::json::array()), "getJointMaxAccelerations");
  for (int k = 0; k < aubo::kArmJoints; ++k)
    if (!(a[k] > 0)) throw RpcError("getJointMaxAccelerations: element " + std::to_string(k) + " is not positive");
  return a;
}

Modes Controller::modes() {
  Modes m;
  m.robot = mode_value(call("RobotState.getRobotModeType", nlohmann::json::array()), "getRobotModeType", true);
  m.safety = mode_value(call("RobotState.getSafetyModeType", nlohmann::json::array()), "getSafetyModeType", false);
  return m;
}

void Controller::set_servo_mode(bool on) {
  const int64_t rc = integer_in(call("MotionControl.setServoMode", {on}), "setServoMode", INT32_MIN, INT32_MAX);
  if (rc != 0) throw RpcError("setServoMode(" + std::string(on ? "true" : "false") + ") returned " + std::to_string(rc));
}

int64_t Controller::move_joint(const ArmJoints &q, double acc, double speed) {
  return integer_in(call("MotionControl.moveJoint", {q, acc, speed, 0.0, 0.0}), "moveJoint", INT32_MIN, INT32_MAX);
}

int64_t Controller::servo_joint(const ArmJoints &q, double period_s, double timeout_s) {
  // ARCS uses only q and t (the period); a, v, lookahead time and gain are passed along unused.
  const nlohmann::json rc = call("MotionControl.servoJoint", {q, 1.0, 1.0, period_s, 0.1, 200}, timeout_s);
  return integer_in(rc, "servoJoint", INT32_MIN, INT32_MAX);
}

// RegisterControl is the controller's, not the robot's: its calls are not scoped by the robot's name.
void Controller::set_watchdog(const std::string &key, double timeout_s, int action) {
  const nlohmann::json rc = request("RegisterControl.setWatchDog", {key, timeout_s, action}, -1);
  if (const int64_t c = integer_in(rc, "setWatchDog", INT32_MIN, INT32_MAX); c != 0)
    throw RpcError("setWatchDog returned " + std::to_string(c));
}

void Controller::feed_watchdog(const std::string &key, int64_t value) {
  const nlohmann::json rc = request("RegisterControl.setInt32", {key, value}, -1);
  if (const int64_t c = integer_in(rc, "setInt32", INT32_MIN, INT32_MAX); c != 0)
    throw RpcError("setInt32 (the watchdog's variable) returned " + std::to_string(c));
}

std::string Controller::stop(double deadline_s, const std::function<void(const std::string &)> &warn) {
  // The stop keeps its own deadline: the host's interrupt asks for exactly this stop, it must not cut it short.
  struct Detached {
    RpcClient &rpc;
    const Interrupt *interrupt;
    ~Detached() { rpc.set_interrupt(interrupt); }
  } detached{rpc_, rpc_.interrupt()};
  rpc_.set_interrupt(nullptr);
  return stop_within(deadline_s, warn);
}

std::string Controller::stop_within(double deadline_s, const std::function<void(const std::string &)> &warn) {
  const auto start = Clock::now();
  const auto deadline = start + duration(deadline_s), half = start + duration(0.5 * deadline_s);
  const std::string method = scoped("MotionControl.stopJoint");
  const nlohmann::json params = {10.0};  // rad/s^2
  std::string why;
  bool answered = false, reconnected = false;  // an answer came on this link; the one reconnect was made
  auto add = [&why](const std::string &what) { why += (why.empty() ? "" : "; ") + what; };
  for (;;) {
    const double left = seconds(deadline - Clock::now());
    if (left <= 0) return why.empty() ? "no time left for stopJoint" : why;
    if (!rpc_.connected()) {
      if (reconnected) return why;
      reconnected = true;
      try {
        rpc_.connect(host_, port_, left);
      } catch (const RpcError &e) {
        add(std::string("after a reconnect: ") + e.what());
        return why;
      }
      continue;
    }
    // On the link it had, a stop waits at most until half the deadline, leaving the rest to the reconnect; once
    // the controller answered there, the link works and retries may use all of it.
    const double wait = reconnected || answered ? left : seconds(half - Clock::now());
    try {
      if (wait <= 0) throw RpcTimeout(peer_ + ": stopJoint: no answer within half of the stop's deadline");
      const nlohmann::json rc = rpc_.call_skipping(method, params, wait);
      answered = true;
      if (rc.is_number_integer() && rc.get<int64_t>() == 0) return "";
      why = "stopJoint refused: returned " + shown(rc);
    } catch (const RemoteError &e) {
      answered = true;
      why = std::string("stopJoint refused: ") + e.what();
    } catch (const RpcError &e) {
      add((reconnected ? "after a reconnect: " : "") + std::string(e.what()));
      rpc_.close();
      continue;
    }
    if (warn) warn(why + "; sending it again");
    std::this_thread::sleep_until(std::min(Clock::now() + std::chrono::milliseconds(10), deadline));
  }
}

}  // namespace aacher::bridge
