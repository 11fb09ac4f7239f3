// The controller inside aubo_emulator: the bridge's subset of AUBO's ARCS JSON-RPC interface (one robot), the
// arm simulated by aubo_sim in lock-step (one servoJoint = one control period), robot, safety and servo modes,
// the controller's watchdog (RegisterControl.setWatchDog), an optional servo timeout, a log of every motion
// target and stop received, and faults on request. main.cpp serves it over TCP.
#pragma once

#include <array>
#include <chrono>
#include <cstdio>
#include <list>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "aubo_sim.hpp"

namespace aacher::emulator {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using Arm = std::array<double, 6>;

struct Faults {
  int delay_ms = 0, jitter_ms = 0;
  bool stop_answering = false;
  bool frozen = false;                  // servoJoint is accepted but the arm does not move (a blocked arm)
  int servo_code = 0, servo_count = 0;  // servoJoint answers servo_code for the next servo_count calls (-1: always)
  int garbage = 0, huge_line = 0, wrong_id = 0, wrong_type = 0;  // next N answers corrupted this way
  std::string result_method;            // the next result_count answers to this method carry result
  json result;
  int result_count = 0;
  bool stream_stalled = false;           // the state stream sends nothing until stream_stall_until
  Clock::time_point stream_stall_until;  // (time_point::max(): until clear)
  int chatter = -1;                      // 0: "x" lines, 1: answers of a wrong id, written without end to every
                                         // client that sent a controller request, which goes unanswered; -1: off
  int stop_code = 0, stop_count = 0;     // stopJoint answers stop_code (the arm goes on) for the next stop_count
};

// RegisterControl.setWatchDog: when the named variable `key` is not written (RegisterControl.setInt32) for
// `timeout` s, the controller takes `action` and deletes the watchdog.
struct Watchdog {
  double timeout = 0;
  int action = 0;  // 0 none, 1 pause, 2 stop, 3 protective stop
  Clock::time_point fed;
};

struct Client {
  int fd = -1;
  bool robot = false;  // it sent a controller request, not only emulator.* ones (chatter goes to such clients)
  std::string in, out;
  struct Due {
    Clock::time_point at;
    std::string bytes;
  };
  std::list<Due> scheduled;
};

struct Emulator {
  std::string robot_name = "rob1";  // what getRobotNames answers; robot calls are "<name>.Class.method"
  std::unique_ptr<aubo::AuboSim> sim;
  bool collisions = true;
  double sim_period = 0.1;
  int robot_mode = 8, safety_mode = 1;
  bool servo_mode = false;
  int servo_timeout_periods = 0;   // > 0: servo mode without a servoJoint for that many periods stops the arm
  Clock::time_point last_servo;    // the last servoJoint, or entering servo mode
  bool advance_pending = false;    // an accepted servoJoint whose period is still to simulate (after its answer)
  Arm last_target{};
  Faults f;
  std::map<std::string, Watchdog> watchdogs;  // by the named variable each watches
  FILE *log = nullptr;
  std::mt19937 rng{7};
  std::vector<std::unique_ptr<Client>> clients;
  int drop_others_of = -2;  // set by drop_connection: close every client but this fd after the answer
  // The state stream (the emulator's stand-in for RTDE): one JSON line per sample to every stream client.
  std::vector<int> stream_clients;
  std::chrono::milliseconds stream_interval{10};
  Clock::time_point next_sample = Clock::now();
  Clock::time_point t0 = Clock::now();

  // Sends one sample to every stream client when one is due (and the stream is not stalled); drops a client whose
  // socket fails or is full (a reader that does not keep up).
  void stream_tick();
  // One request line in, zero or one answer scheduled on c.
  void handle(Client &c, const std::string &line);
  // Simulates the period of the last accepted servoJoint, if that is still to do. Every robot call does it first,
  // so what comes after a servoJoint sees the arm at the end of its period.
  void advance();
  // The servo timeout and the watchdogs: stops the arm when one has expired. Returns the ms until the next
  // expiry (at most `cap`), for the poll loop's timeout.
  int check_timers(int cap);
  // Chatter bytes for c when the chatter fault is on and c's output is short.
  void chatter(Client &c) const;
  // emulator.injectFault's params {"fault": NAME, "value": N, "count": N, "method": M, "result": R}.
  json inject(const json &params, int from_fd);

 private:
  Arm arm() const;
  void log_line(const char *what, const Arm &q, int code);
  int mode_code() const;
  int check_limits(const Arm &q) const;
  int servo_joint(const json &params);
  int move_joint(const json &params);
  int stop_joint();
  void halt(const char *what, int code);  // stops the arm where it is, leaves servo mode, logs `what`
  json register_call(const std::string &call, const json &params);
  json dispatch(const std::string &method, const json &params, int from_fd);
  json robot_call(const std::string &call, const json &params);  // call: without the robot's scope
  std::string corrupt(const std::string &method, json &ans);
};

}  // namespace aacher::emulator
