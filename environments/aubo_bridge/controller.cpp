#include "controller.hpp"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>

#include "arcs.hpp"

namespace aacher::bridge {
namespace arcs = aubo::arcs;
namespace {

using Clock = std::chrono::steady_clock;

std::string shown(const nlohmann::json &v) { return v.dump().substr(0, 80); }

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

nlohmann::json Controller::call(const char *name, const nlohmann::json &params, double timeout_s) {
  return rpc_.call(scoped(name), params, timeout_s > 0 ? timeout_s : request_timeout_);
}

ArmJoints Controller::joints() {
  const nlohmann::json v = call("RobotState.getJointPositions", nlohmann::json::array());
  if (!v.is_array() || v.size() != aubo::kArmJoints)
    throw RpcError("getJointPositions: expected 6 numbers, got " + shown(v));
  ArmJoints q{};
  for (int k = 0; k < aubo::kArmJoints; ++k) {
    if (!v[k].is_number() || !std::isfinite(v[k].get<double>()))
      throw RpcError("getJointPositions: element " + std::to_string(k) + " is not a finite number");
    q[k] = v[k].get<double>();
  }
  return q;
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

std::string Controller::stop(double deadline_s) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(deadline_s));
  auto left = [&] { return std::chrono::duration<double>(deadline - Clock::now()).count(); };
  const nlohmann::json params = {10.0};  // rad/s^2
  std::string why;
  if (rpc_.connected()) {  // half the deadline on this link, the rest for one reconnect
    try {
      rpc_.call_skipping(scoped("MotionControl.stopJoint"), params, 0.5 * deadline_s);
      return "";
    } catch (const RpcError &e) {
      why = e.what();
    }
  }
  rpc_.close();
  try {
    rpc_.connect(host_, port_, std::max(left(), 1e-3));
    rpc_.call(scoped("MotionControl.stopJoint"), params, std::max(left(), 1e-3));
    return "";
  } catch (const RpcError &e) {
    rpc_.close();
    return (why.empty() ? "" : why + "; after a reconnect: ") + e.what();
  }
}

}  // namespace aacher::bridge
