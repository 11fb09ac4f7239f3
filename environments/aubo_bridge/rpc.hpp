// A JSON-RPC 2.0 client over TCP, one JSON object per line, with a deadline on every call, and the reader of the
// emulator's state stream. Used by the bridge and by the tests that talk to the emulator. Any failure is an
// RpcError naming what went wrong.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "arcs.hpp"

namespace aacher::bridge {

using aubo::arcs::kMaxLine;

class RpcError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The peer answered with a JSON-RPC error object: the link is fine, the request was refused.
class RemoteError : public RpcError {
 public:
  using RpcError::RpcError;
};

// The deadline passed before the answer came (or before the request was sent).
class RpcTimeout : public RpcError {
 public:
  using RpcError::RpcError;
};

// The host asked the env to stop (Interrupt): the call that was waiting ends, and so does every later one.
class Interrupted : public RpcError {
 public:
  using RpcError::RpcError;
};

// The host's request to stop (AACHER_INTERRUPT_EXTENSION), raised from any thread: an eventfd that every wait of
// a link polls beside its socket, so a blocked call returns at once; it stays readable, so every later wait
// returns at once too. A link without one (set_interrupt(nullptr)) waits out its deadlines: the stop's.
class Interrupt {
 public:
  Interrupt();  // std::system_error when no eventfd can be made
  ~Interrupt();
  Interrupt(const Interrupt &) = delete;
  Interrupt &operator=(const Interrupt &) = delete;
  void raise() noexcept;  // thread-safe, never blocks
  bool raised() const noexcept { return raised_.load(); }
  int fd() const { return fd_; }
  void check() const;  // throws Interrupted when raised
  // Sleeps until t, by the clock; throws Interrupted when raised before or meanwhile.
  void sleep_until(std::chrono::steady_clock::time_point t) const;

 private:
  int fd_ = -1;
  std::atomic<bool> raised_{false};
};

class RpcClient {
 public:
  RpcClient() = default;
  ~RpcClient();
  RpcClient(const RpcClient &) = delete;
  RpcClient &operator=(const RpcClient &) = delete;

  // Throws RpcError when the connection is not up within timeout_s.
  void connect(const std::string &host, int port, double timeout_s);
  // Takes over a connected non-blocking stream socket (the fuzzer's socketpair) in place of connect().
  void attach(int fd, const std::string &peer);
  bool connected() const { return fd_ >= 0; }
  // Connects, sends and waits also end when `interrupt` is raised (Interrupted, the link then broken); nullptr:
  // only the deadlines end them. Not owned; set by the env's own thread.
  void set_interrupt(const Interrupt *interrupt) { interrupt_ = interrupt; }
  const Interrupt *interrupt() const { return interrupt_; }
  // The link failed (timeout, lost socket, malformed answer): later bytes no longer match requests in order.
  bool broken() const { return broken_; }
  void close();
  // Sends one request and waits at most timeout_s for its answer, by the clock: bytes that keep arriving do not
  // extend it; returns "result". A timeout (RpcTimeout), a lost socket or a malformed answer (not JSON, too long,
  // wrong id, no result) marks the link broken and throws RpcError (the socket stays open, so a stop can still be
  // sent on it); a JSON-RPC error object throws RemoteError. A broken link refuses further calls.
  nlohmann::json call(const std::string &method, const nlohmann::json &params, double timeout_s);
  // The same on a link that may be broken: the answer is the line that carries this request's id; other lines
  // (late answers, garbage, over-long lines) are skipped. For the stop after a fault.
  nlohmann::json call_skipping(const std::string &method, const nlohmann::json &params, double timeout_s);

 private:
  [[noreturn]] void fail(const std::string &what);
  [[noreturn]] void fail_timeout(const std::string &what);
  [[noreturn]] void fail_interrupted(const std::string &method);
  void send_request(const std::string &method, const nlohmann::json &params, int64_t id, double timeout_s);
  bool next_line(const std::string &method, std::string &line, std::chrono::steady_clock::time_point deadline,
                 bool skip_long);
  nlohmann::json result_of(const std::string &method, const nlohmann::json &answer);
  int wake_fd() const { return interrupt_ ? interrupt_->fd() : -1; }
  int fd_ = -1;
  const Interrupt *interrupt_ = nullptr;
  bool broken_ = false;
  bool skipping_long_ = false;  // dropping the rest of an over-long line
  std::string buf_;             // bytes received past the last complete line
  int64_t next_id_ = 1;
  std::string peer_;
};

// The emulator's state stream, a stand-in for RTDE (whose format this does not read): one JSON object per line, at
// its rate. The bridge reads it without blocking and uses the time of the last sample as a watchdog. Any failure (a
// closed socket, a line that is not a sample, a line longer than kMaxLine) closes it and throws RpcError.
class StateStream {
 public:
  StateStream() = default;
  ~StateStream();
  StateStream(const StateStream &) = delete;
  StateStream &operator=(const StateStream &) = delete;

  void connect(const std::string &host, int port, double timeout_s);
  // Takes over a connected non-blocking stream socket (the fuzzer's socketpair) in place of connect().
  void attach(int fd, const std::string &peer);
  bool connected() const { return fd_ >= 0; }
  void set_interrupt(const Interrupt *interrupt) { interrupt_ = interrupt; }  // as RpcClient's
  void close();
  // Reads every sample that arrives within wait_s (0: only what is there now), by the clock: a stream that keeps
  // sending does not extend it; returns how many.
  int pump(double wait_s);
  // Seconds since the last sample arrived (infinity before the first).
  double age_s() const;

 private:
  [[noreturn]] void fail(const std::string &what);
  int fd_ = -1;
  const Interrupt *interrupt_ = nullptr;
  std::string buf_;
  std::string peer_;
  int64_t samples_ = 0;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace aacher::bridge
