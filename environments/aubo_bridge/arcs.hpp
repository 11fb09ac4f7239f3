// Facts of AUBO's ARCS controller interface that the bridge and the controller emulator share: ports, the mode
// enums (values and the names JSON-RPC answers with), the motion calls' return codes. Sources: AUBO's SDK headers
// (aubo/type_def.h, aubo/robot/robot_state.h, aubo/robot/motion_control.h) as environments/aubo_bridge/README.md
// lists them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

namespace aacher::aubo::arcs {

inline constexpr int kRpcPort = 30004;   // JSON-RPC 2.0 over TCP
inline constexpr int kRtdePort = 30010;  // RTDE (state stream) over TCP
// Longest line either side accepts from its peer; a longer one is a protocol error (a hostile or broken peer).
inline constexpr size_t kMaxLine = size_t{1} << 20;

// RobotModeType: -1 NoController .. 10 Error. The controller answers getRobotModeType with the name.
inline constexpr int kRobotModeFirst = -1, kRobotModeLast = 10, kRunning = 8;
inline const char *const kRobotModeNames[] = {"NoController", "Disconnected", "ConfirmSafety", "Booting",
                                              "PowerOff",     "PowerOn",      "Idle",          "BrakeReleasing",
                                              "BackDrive",    "Running",      "Maintaince",    "Error"};
// SafetyModeType: 0 Undefined .. 9 Fault. The controller answers getSafetyModeType with the name.
inline constexpr int kSafetyModeFirst = 0, kSafetyModeLast = 9, kNormal = 1, kReducedMode = 2, kProtectiveStop = 5,
                     kSystemEmergencyStop = 7, kFault = 9;
inline const char *const kSafetyModeNames[] = {"Undefined",     "Normal",        "ReducedMode",
                                               "Recovery",      "Violation",     "ProtectiveStop",
                                               "SafeguardStop", "SystemEmergencyStop", "RobotEmergencyStop",
                                               "Fault"};
inline constexpr int kIdle = 5, kError = 10;

inline const char *robot_mode_name(int64_t m) {
  return m >= kRobotModeFirst && m <= kRobotModeLast ? kRobotModeNames[m - kRobotModeFirst] : "Unknown";
}
inline const char *safety_mode_name(int64_t m) {
  return m >= kSafetyModeFirst && m <= kSafetyModeLast ? kSafetyModeNames[m - kSafetyModeFirst] : "Unknown";
}
inline std::optional<int> robot_mode_value(const std::string &name) {
  for (int m = kRobotModeFirst; m <= kRobotModeLast; ++m)
    if (name == robot_mode_name(m)) return m;
  return std::nullopt;
}
inline std::optional<int> safety_mode_value(const std::string &name) {
  for (int m = kSafetyModeFirst; m <= kSafetyModeLast; ++m)
    if (name == safety_mode_name(m)) return m;
  return std::nullopt;
}

// Return codes of servoJoint / moveJoint (positive: warning, negative: error).
inline constexpr int kBadState = 1, kQueueFull = 2, kBusy = 3, kNotRunning = -1, kTimeout = -4, kOverLimit = -5,
                     kNotInServoMode = -13;
inline const char *motion_code_name(int64_t c) {
  switch (c) {
    case 0: return "ok";
    case kBadState: return "safety mode not normal";
    case kQueueFull: return "queue full";
    case kBusy: return "busy";
    case kNotInServoMode: return "not in servo mode";
    case kNotRunning: return "robot not running";
    case kTimeout: return "timeout";
    case kOverLimit: return "position or speed over limit";
    default: return "unknown code";
  }
}

}  // namespace aacher::aubo::arcs
