// A JSON-RPC 2.0 client over TCP, one JSON object per line, with a deadline on every call. Used by the bridge
// plugin and by the tests that talk to the emulator. Any failure is an RpcError naming what went wrong.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

namespace aacher::bridge {

// Longest line accepted from a peer; a longer one is a protocol error (a hostile or broken peer).
inline constexpr size_t kMaxLine = size_t{1} << 20;

class RpcError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The peer answered with a JSON-RPC error object: the link is fine, the request was refused.
class RemoteError : public RpcError {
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
  bool connected() const { return fd_ >= 0; }
  void close();
  // Sends one request and waits at most timeout_s for its answer; returns "result". A timeout, a lost socket, a
  // malformed answer (not JSON, too long, wrong id, no result) closes the connection, since later bytes can no
  // longer be matched to requests, and throws RpcError; a JSON-RPC error object throws RemoteError.
  nlohmann::json call(const std::string &method, const nlohmann::json &params, double timeout_s);

 private:
  [[noreturn]] void fail(const std::string &what);
  int fd_ = -1;
  std::string buf_;  // bytes received past the last complete line
  int64_t next_id_ = 1;
  std::string peer_;
};

}  // namespace aacher::bridge
