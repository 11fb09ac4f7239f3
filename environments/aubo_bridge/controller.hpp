// The ARCS controller calls the bridge makes, typed and checked: every reply is validated (shape, finite numbers,
// 64-bit integers in range, mode names) before the bridge acts on it, and the stop works on a failed link too.
#pragma once

#include <cstdint>
#include <string>

#include "capsules.hpp"
#include "rpc.hpp"

namespace aacher::bridge {

using aubo::ArmJoints;

struct Modes {
  int robot = -1, safety = 0;  // RobotModeType, SafetyModeType values (arcs.hpp)
};

// An integer reply as int64 in [lo, hi], else RpcError naming what and the value: no silent narrowing.
int64_t integer_in(const nlohmann::json &v, const std::string &what, int64_t lo, int64_t hi);

class Controller {
 public:
  // Connects within timeout_s and asks for the robot's name (getRobotNames), which scopes every robot call
  // ("rob1.RobotState.getJointPositions"). Throws RpcError.
  void connect(const std::string &host, int port, double timeout_s, double request_timeout_s);
  // The same over a connected socket (RpcClient::attach); a stop's reconnect then has no address and fails.
  void attach(int fd, double request_timeout_s);
  bool connected() const { return rpc_.connected(); }
  void close() { rpc_.close(); }
  const std::string &peer() const { return peer_; }

  ArmJoints joints();  // getJointPositions: 6 finite angles, rad
  Modes modes();       // getRobotModeType, getSafetyModeType: names (as ARCS answers) or integers in range
  void set_servo_mode(bool on);
  // moveJoint / servoJoint; return the controller's code (0: accepted; arcs.hpp names the others).
  int64_t move_joint(const ArmJoints &q, double acc, double speed);
  int64_t servo_joint(const ArmJoints &q, double period_s, double timeout_s);
  // stopJoint within deadline_s, never throws: on the link when it is up (after a protocol fault the stale
  // answers are skipped), else, or when that gets no answer, once more on a fresh connection. "" when the
  // controller confirmed the stop, else why not.
  std::string stop(double deadline_s);

 private:
  void ask_robot_name();  // getRobotNames: the first name scopes every robot call
  nlohmann::json call(const char *name, const nlohmann::json &params, double timeout_s = -1);
  std::string scoped(const char *name) const { return robot_ + "." + name; }
  RpcClient rpc_;
  std::string host_, peer_, robot_ = "rob1";
  int port_ = 0;
  double request_timeout_ = 0.2;
};

}  // namespace aacher::bridge
