// The ARCS controller calls the bridge makes, typed and checked: every reply is validated (shape, finite numbers,
// 64-bit integers in range, mode names) before the bridge acts on it, and the stop works on a failed link too.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "capsules.hpp"
#include "rpc.hpp"

namespace aacher::bridge {

using aubo::ArmJoints;

struct Modes {
  int robot = -1, safety = 0;  // RobotModeType, SafetyModeType values (arcs.hpp)
};

// The requests of one step took longer than its time budget (Controller::set_budget).
class BudgetError : public RpcError {
 public:
  using RpcError::RpcError;
};

// An integer reply as int64 in [lo, hi], else RpcError naming what and the value: no silent narrowing.
int64_t integer_in(const nlohmann::json &v, const std::string &what, int64_t lo, int64_t hi);

// The first bytes of s, at most n, cut on a UTF-8 character boundary (for quoting replies in messages).
std::string utf8_prefix(const std::string &s, size_t n);

class Controller {
 public:
  // Connects within timeout_s and asks for the robot's name (getRobotNames), which scopes every robot call
  // ("rob1.RobotState.getJointPositions"). Throws RpcError.
  void connect(const std::string &host, int port, double timeout_s, double request_timeout_s);
  // The same over a connected socket (RpcClient::attach); a stop's reconnect then has no address and fails.
  void attach(int fd, double request_timeout_s);
  bool connected() const { return rpc_.connected(); }
  // The link failed (RpcClient::broken): only the stop goes over it until it is closed.
  bool broken() const { return rpc_.broken(); }
  void close() { rpc_.close(); }
  const std::string &peer() const { return peer_; }
  // Every call but the stop also ends when `interrupt` is raised (RpcClient::set_interrupt).
  void set_interrupt(const Interrupt *interrupt) { rpc_.set_interrupt(interrupt); }

  // From set_budget until clear_budget, the requests share budget_s seconds: each waits at most what is left of
  // it (and request_timeout_s), and one that finds it spent, or runs out of it, throws BudgetError naming `what`
  // (e.g. "control_period 0.1 s") and the request. The stop keeps its own deadline.
  void set_budget(double budget_s, const std::string &what);
  void clear_budget() { budget_s_ = -1; }

  ArmJoints joints();  // getJointPositions: 6 finite angles, rad
  Modes modes();       // getRobotModeType, getSafetyModeType: names (as ARCS answers) or integers in range
  // RobotConfig.getJointMaxAccelerations: the controller's joint acceleration limits, 6 finite positive, rad/s^2.
  ArmJoints max_accelerations();
  void set_servo_mode(bool on);
  // moveJoint / servoJoint; return the controller's code (0: accepted; arcs.hpp names the others).
  int64_t move_joint(const ArmJoints &q, double acc, double speed);
  int64_t servo_joint(const ArmJoints &q, double period_s, double timeout_s);
  // RegisterControl.setWatchDog(key, timeout_s, action): the controller takes `action` when the named variable
  // `key` is not written for timeout_s; feed_watchdog writes it (RegisterControl.setInt32). Throw RpcError.
  void set_watchdog(const std::string &key, double timeout_s, int action);
  void feed_watchdog(const std::string &key, int64_t value);
  // stopJoint within deadline_s, never throws: on the link when it is up (after a protocol fault the stale
  // answers are skipped), else, or when that gets no answer, once more on a fresh connection. A stop the
  // controller refuses (a non-zero code or an error object) is retried until the deadline, each refusal passed to
  // `warn`. An interrupt does not shorten it. "" when the controller confirmed the stop, else why not.
  std::string stop(double deadline_s, const std::function<void(const std::string &)> &warn = {});

 private:
  void ask_robot_name();  // getRobotNames: the first name scopes every robot call
  std::string stop_within(double deadline_s, const std::function<void(const std::string &)> &warn);
  nlohmann::json call(const char *name, const nlohmann::json &params, double timeout_s = -1);
  nlohmann::json request(const std::string &method, const nlohmann::json &params, double timeout_s);
  std::string scoped(const char *name) const { return robot_ + "." + name; }
  RpcClient rpc_;
  std::string host_, peer_, robot_ = "rob1";
  int port_ = 0;
  double request_timeout_ = 0.2;
  double budget_s_ = -1;  // < 0: no budget
  std::string budget_what_;
  double budget_spent_ = 0;  // seconds the requests took since set_budget
};

}  // namespace aacher::bridge
