#include "emulator.hpp"

#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "arcs.hpp"

namespace aacher::emulator {
namespace arcs = aubo::arcs;
using aubo::kDriven;

void Emulator::stream_tick() {
  const auto now = Clock::now();
  if (now < next_sample) return;
  next_sample = now + stream_interval;
  if (f.stream_stalled && now < f.stream_stall_until) return;
  f.stream_stalled = false;
  const std::string line = json({{"t", std::chrono::duration<double>(now - t0).count()},
                                 {"q", arm()},
                                 {"robot_mode", robot_mode},
                                 {"safety_mode", safety_mode}})
                               .dump() +
                           "\n";
  for (size_t i = stream_clients.size(); i-- > 0;) {
    const ssize_t n = ::send(stream_clients[i], line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n != static_cast<ssize_t>(line.size())) {
      ::close(stream_clients[i]);
      stream_clients.erase(stream_clients.begin() + static_cast<long>(i));
    }
  }
}

Arm Emulator::arm() const {
  const aubo::Joints q = sim->q();
  return {q[0], q[1], q[2], q[3], 0.0, 0.0};
}

// One line "kind q1..q6 code" per motion target (servo, move) and per stop, for the tests to read back.
void Emulator::log_line(const char *what, const Arm &q, int code) {
  if (!log) return;
  std::fprintf(log, "%s", what);
  for (double v : q) std::fprintf(log, " %.17g", v);
  std::fprintf(log, " %d\n", code);
  std::fflush(log);
}

int Emulator::mode_code() const {
  if (robot_mode != arcs::kRunning) return arcs::kNotRunning;
  if (safety_mode != arcs::kNormal && safety_mode != arcs::kReducedMode) return arcs::kBadState;
  return 0;
}

// 0 when q is a valid arm configuration (held wrist joints at 0, the rest inside the URDF limits), else -5.
int Emulator::check_limits(const Arm &q) const {
  const aubo::Joints lo = sim->lower_limits(), hi = sim->upper_limits();
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(q[k])) return arcs::kOverLimit;
    if (k >= kDriven && std::fabs(q[k]) > 1e-9) return arcs::kOverLimit;  // the model welds wrist2/wrist3 at 0
    if (k < kDriven && (q[k] < lo[k] || q[k] > hi[k])) return arcs::kOverLimit;
  }
  return 0;
}

namespace {

Arm joints_param(const json &params) {
  if (!params.is_array() || params.empty() || !params[0].is_array() || params[0].size() != 6)
    throw std::invalid_argument("params[0] must be a list of 6 joint positions");
  Arm q{};
  for (int k = 0; k < 6; ++k) {
    if (!params[0][k].is_number()) throw std::invalid_argument("params[0] must hold numbers");
    q[k] = params[0][k].get<double>();
  }
  return q;
}

}  // namespace

int Emulator::servo_joint(const json &params) {
  const Arm q = joints_param(params);
  int code = mode_code();
  if (code == 0 && !servo_mode) code = arcs::kNotInServoMode;
  if (code == 0 && f.servo_count != 0) {
    code = f.servo_code;
    if (f.servo_count > 0) --f.servo_count;
  }
  if (code == 0) code = check_limits(q);
  if (code == 0) {  // the set-point speed the controller would have to follow
    const aubo::Joints v = sim->velocity_limits();
    const double period = params.size() > 3 && params[3].is_number() && params[3].get<double>() > 0
                              ? params[3].get<double>() : sim_period;
    for (int k = 0; k < kDriven; ++k)
      if (std::fabs(q[k] - last_target[k]) / period > v[k] * 1.001) code = arcs::kOverLimit;
  }
  log_line("servo", q, code);
  if (code != 0) return code;
  last_target = q;
  last_servo = Clock::now();
  if (f.frozen) return 0;  // accepted, but the arm is blocked where it is
  sim->command({q[0], q[1], q[2], q[3]});
  advance_pending = true;  // simulated once the answer is out, as the arm moves while the client waits
  return 0;
}

void Emulator::advance() {
  if (!advance_pending) return;
  advance_pending = false;
  sim->advance();
  if (collisions) {
    const std::string c = sim->collision();
    if (!c.empty()) {
      std::fprintf(stderr, "aubo_emulator: collision (%s): protective stop\n", c.c_str());
      safety_mode = arcs::kProtectiveStop;
      sim->set_state(sim->q());
    }
  }
}

int Emulator::move_joint(const json &params) {
  const Arm q = joints_param(params);
  int code = mode_code();
  if (code == 0) code = check_limits(q);
  log_line("move", q, code);
  if (code != 0) return code;
  // A planned move is not simulated: the arm is put at rest at its end (the bridge only waits for it).
  last_target = q;
  if (!f.frozen) sim->set_state({q[0], q[1], q[2], q[3]});
  return 0;
}

int Emulator::stop_joint() {
  if (f.stop_count != 0) {  // refused: the arm goes on
    if (f.stop_count > 0) --f.stop_count;
    log_line("stop", arm(), f.stop_code);
    return f.stop_code;
  }
  sim->set_state(sim->q());
  last_target = arm();
  log_line("stop", last_target, 0);
  return 0;
}

void Emulator::halt(const char *what, int code) {
  sim->set_state(sim->q());
  last_target = arm();
  servo_mode = false;
  log_line(what, last_target, code);
}

int Emulator::check_timers(int cap) {
  const auto now = Clock::now();
  auto ms_until = [&](Clock::time_point t) {
    return static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(t - now).count()) + 1;
  };
  int wait = cap;
  if (servo_mode && servo_timeout_periods > 0) {
    const auto due = last_servo + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(servo_timeout_periods * sim_period));
    if (now >= due) {
      std::fprintf(stderr, "aubo_emulator: servo timeout: no servoJoint for %d periods, arm stopped, servo mode off\n",
                   servo_timeout_periods);
      halt("timeout", 0);
    } else {
      wait = std::min(wait, ms_until(due));
    }
  }
  for (auto it = watchdogs.begin(); it != watchdogs.end();) {
    const auto due = it->second.fed + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(it->second.timeout));
    if (now < due) {
      wait = std::min(wait, ms_until(due));
      ++it;
      continue;
    }
    const int action = it->second.action;
    std::fprintf(stderr, "aubo_emulator: watchdog '%s' fired (action %d)\n", it->first.c_str(), action);
    if (action == 3) safety_mode = arcs::kProtectiveStop;
    if (action != 0) halt("watchdog", action);
    it = watchdogs.erase(it);  // a watchdog that fired is deleted
  }
  return std::max(wait, 0);
}

void Emulator::chatter(Client &c) const {
  if (f.chatter < 0 || !c.robot || c.out.size() > 65536) return;
  const std::string line = f.chatter == 0 ? "x\n" : "{\"jsonrpc\": \"2.0\", \"id\": 123456789, \"result\": 0}\n";
  for (int k = 0; k < 1000; ++k) c.out += line;
}

// RegisterControl: named variables and the watchdog that watches one of them (not scoped by the robot's name).
json Emulator::register_call(const std::string &call, const json &params) {
  if (call == "setWatchDog") {  // [key, timeout s (>= 0.1), action 0..3]
    if (!params.is_array() || params.size() != 3 || !params[0].is_string() || !params[1].is_number() ||
        !params[2].is_number_integer())
      throw std::invalid_argument("params must be [key, timeout, action]");
    const double timeout = params[1].get<double>();
    const int action = params[2].get<int>();
    if (!(timeout >= 0.1) || action < 0 || action > 3)
      throw std::invalid_argument("timeout must be >= 0.1 s and action 0..3");
    watchdogs[params[0].get<std::string>()] = {timeout, action, Clock::now()};
    return 0;
  }
  if (call == "setInt32") {  // [key, value]: writing the variable feeds its watchdog (the value is not kept)
    if (!params.is_array() || params.size() != 2 || !params[0].is_string() || !params[1].is_number_integer())
      throw std::invalid_argument("params must be [key, value]");
    if (const auto w = watchdogs.find(params[0].get<std::string>()); w != watchdogs.end()) w->second.fed = Clock::now();
    return 0;
  }
  throw std::out_of_range("method not found: RegisterControl." + call);
}

json Emulator::inject(const json &params, int from_fd) {
  if (!params.is_object() || !params.contains("fault") || !params["fault"].is_string())
    throw std::invalid_argument("params must be {\"fault\": NAME, \"value\": N}");
  const std::string name = params["fault"];
  const int value = params.contains("value") && params["value"].is_number_integer() ? params["value"].get<int>() : 1;
  const int count = params.contains("count") && params["count"].is_number_integer() ? params["count"].get<int>() : -1;
  if (name == "stall_stream") {  // value ms without samples; <= 0: until clear
    f.stream_stalled = true;
    f.stream_stall_until = value > 0 ? Clock::now() + std::chrono::milliseconds(value) : Clock::time_point::max();
  } else if (name == "clear") {
    f = Faults{};
    robot_mode = arcs::kRunning;
    safety_mode = arcs::kNormal;
  } else if (name == "drop_connection") {
    drop_others_of = from_fd;
  } else if (name == "delay_ms") {
    f.delay_ms = value;
  } else if (name == "jitter_ms") {
    f.jitter_ms = value;
  } else if (name == "stop_answering") {
    f.stop_answering = true;
  } else if (name == "freeze_arm") {  // servoJoint and moveJoint are accepted, the arm stays where it is
    f.frozen = true;
  } else if (name == "protective_stop") {
    safety_mode = arcs::kProtectiveStop;
  } else if (name == "estop") {
    safety_mode = arcs::kSystemEmergencyStop;
    robot_mode = arcs::kIdle;  // an emergency stop drops the arm to Idle
  } else if (name == "fault_mode") {
    safety_mode = arcs::kFault;
    robot_mode = arcs::kError;
  } else if (name == "servo_error") {
    f.servo_code = value;
    f.servo_count = count;
  } else if (name == "result") {  // the next `count` answers to `method` carry `result` (any JSON)
    if (!params.contains("method") || !params["method"].is_string() || !params.contains("result"))
      throw std::invalid_argument("fault 'result' needs \"method\" and \"result\"");
    f.result_method = params["method"];
    f.result = params["result"];
    f.result_count = count;
  } else if (name == "chatter") {  // value 0: "x" lines, 1: answers with a wrong id
    f.chatter = value;
  } else if (name == "stop_error") {  // value = code, count = how many stopJoint calls (-1 always)
    f.stop_code = value;
    f.stop_count = count;
  } else if (name == "garbage") {
    f.garbage = value;
  } else if (name == "huge_line") {
    f.huge_line = value;
  } else if (name == "wrong_id") {
    f.wrong_id = value;
  } else if (name == "wrong_type") {
    f.wrong_type = value;
  } else {
    throw std::invalid_argument("unknown fault '" + name + "'");
  }
  std::fprintf(stderr, "aubo_emulator: fault %s %d\n", name.c_str(), value);
  return 0;
}

// A call on the robot, named without its scope. Modes are answered by name, as ARCS does.
json Emulator::robot_call(const std::string &call, const json &params) {
  advance();  // whatever comes after a servoJoint sees the arm at the end of its period
  if (call == "RobotState.getJointPositions") return arm();
  if (call == "RobotState.getRobotModeType") return arcs::robot_mode_name(robot_mode);
  if (call == "RobotState.getSafetyModeType") return arcs::safety_mode_name(safety_mode);
  if (call == "MotionControl.isServoModeEnabled") return servo_mode;
  if (call == "MotionControl.setServoMode") {
    if (!params.is_array() || params.size() != 1 || !params[0].is_boolean())
      throw std::invalid_argument("params must be [true|false]");
    servo_mode = params[0].get<bool>();
    last_target = arm();
    last_servo = Clock::now();
    if (!servo_mode) log_line("exit_servo", last_target, 0);
    return 0;
  }
  // The reply example of AUBO's robot_config.h (rad/s^2).
  if (call == "RobotConfig.getJointMaxAccelerations")
    return json::array({31.104877758314785, 31.104877758314785, 31.104877758314785, 20.73625684294463,
                        20.73625684294463, 20.73625684294463});
  if (call == "MotionControl.servoJoint") return servo_joint(params);
  if (call == "MotionControl.moveJoint") return move_joint(params);
  if (call == "MotionControl.stopJoint") return stop_joint();
  throw std::out_of_range("method not found: " + robot_name + "." + call);
}

json Emulator::dispatch(const std::string &method, const json &params, int from_fd) {
  const std::string scope = robot_name + ".";
  if (method.rfind(scope, 0) == 0) return robot_call(method.substr(scope.size()), params);
  if (method == "getRobotNames") return json::array({robot_name});
  if (method.rfind("RegisterControl.", 0) == 0) return register_call(method.substr(16), params);
  if (method == "emulator.injectFault") return inject(params, from_fd);
  if (method == "emulator.status")
    return {{"robot_mode", robot_mode}, {"safety_mode", safety_mode}, {"servo_mode", servo_mode}};
  throw std::out_of_range("method not found: " + method);
}

// The bytes of an answer under the faults that corrupt answers (never applied to emulator.* requests).
std::string Emulator::corrupt(const std::string &method, json &ans) {
  if (f.result_count != 0 && method == f.result_method && ans.contains("result")) {
    if (f.result_count > 0) --f.result_count;
    ans["result"] = f.result;
  }
  if (f.garbage > 0) {
    --f.garbage;
    return "\x01\x02\xff garbage {{{ not json\n";
  }
  if (f.huge_line > 0) {
    --f.huge_line;
    return std::string(2 * arcs::kMaxLine, 'x') + "\n";
  }
  if (f.wrong_id > 0 && ans["id"].is_number_integer()) {
    --f.wrong_id;
    ans["id"] = ans["id"].get<int64_t>() + 1000;
  } else if (f.wrong_type > 0 && ans.contains("result")) {
    --f.wrong_type;
    ans["result"] = "not what you asked for";
  }
  return ans.dump() + "\n";
}

void Emulator::handle(Client &c, const std::string &line) {
  json req = json::parse(line, nullptr, false);
  json ans = {{"jsonrpc", "2.0"}, {"id", nullptr}};
  std::string method;
  if (req.is_discarded() || !req.is_object()) {
    ans["error"] = {{"code", -32700}, {"message", "parse error: not a JSON object"}};
  } else {
    if (req.contains("id")) ans["id"] = req["id"];
    if (!req.contains("method") || !req["method"].is_string()) {
      ans["error"] = {{"code", -32600}, {"message", "invalid request: no method"}};
    } else {
      method = req["method"];
      try {
        ans["result"] = dispatch(method, req.contains("params") ? req["params"] : json::array(), c.fd);
      } catch (const std::out_of_range &e) {
        ans["error"] = {{"code", -32601}, {"message", e.what()}};
      } catch (const std::exception &e) {
        ans["error"] = {{"code", -32602}, {"message", std::string("invalid params: ") + e.what()}};
      }
    }
  }
  const bool control = method.rfind("emulator.", 0) == 0;  // faults never touch the emulator's own requests
  if (!control && !method.empty()) c.robot = true;
  if (!control && (f.stop_answering || f.chatter >= 0)) return;
  std::string bytes = control ? ans.dump() + "\n" : corrupt(method, ans);
  int delay = control ? 0 : f.delay_ms;
  if (!control && f.jitter_ms > 0) delay += std::uniform_int_distribution<int>(0, f.jitter_ms)(rng);
  c.scheduled.push_back({Clock::now() + std::chrono::milliseconds(delay), std::move(bytes)});
}

}  // namespace aacher::emulator
