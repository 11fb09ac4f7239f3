// A JSON-RPC 2.0 client over TCP, one JSON object per line, with a deadline on every call, and the reader of the
// emulator's state stream. Used by the bridge and by the tests that talk to the emulator. Any failure is an
// RpcError naming what went wrong.
#pragma once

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
  void send_request(const std::string &method, const nlohmann::json &params, int64_t id, double timeout_s);
  bool next_line(const std::string &method, std::string &line, std::chrono::steady_clock::time_point deadline,
                 bool skip_long);
  nlohmann::json result_of(const std::string &method, const nlohmann::json &answer);
  int fd_ = -1;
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
  void close();
  // Reads every sample that arrives within wait_s (0: only what is there now), by the clock: a stream that keeps
  // sending does not extend it; returns how many.
  int pump(double wait_s);
  // Seconds since the last sample arrived (infinity before the first).
  double age_s() const;

 private:
  [[noreturn]] void fail(const std::string &what);
  int fd_ = -1;
  std::string buf_;
  std::string peer_;
  int64_t samples_ = 0;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace aacher::bridge
