// libFuzzer target: the bridge's reading of a controller's replies (environments/aubo_bridge/rpc.cpp and
// controller.cpp). The input is everything the controller sends: the harness writes it into one end of a
// socketpair and closes that end for writing, and the bridge's Controller, attached to the other end, makes its
// calls in a fixed order (getRobotNames, the two modes, the joints, setServoMode, moveJoint, then within a step's
// time budget servoJoint, the acceleration limits, setWatchDog and its variable), then a stop over the same link,
// however it fared (a refused one is sent again). The same bytes are then read as the state stream. Every failure
// must be an RpcError; anything else escaping is a finding.
#include <sys/socket.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "controller.hpp"
#include "rpc.hpp"

namespace {

constexpr size_t kMaxInput = 64 * 1024;  // fits the socket buffer: the harness writes it all before reading

// A socketpair whose far end already holds `data` and is shut down for writing (it stays open, so the bridge's
// requests are accepted and never read): {near, far}.
struct Loaded {
  int near, far;
  ~Loaded() { ::close(far); }  // the near end belongs to whoever attached it
};
Loaded loaded_socket(const uint8_t *data, size_t size) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, sv) != 0) std::abort();
  const int buf = 4 * int(kMaxInput);
  ::setsockopt(sv[1], SOL_SOCKET, SO_SNDBUF, &buf, sizeof buf);
  ::setsockopt(sv[0], SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  for (size_t done = 0; done < size;) {
    const ssize_t n = ::send(sv[1], data + done, size - done, MSG_NOSIGNAL);
    if (n <= 0) std::abort();  // the buffer is sized for kMaxInput
    done += size_t(n);
  }
  ::shutdown(sv[1], SHUT_WR);
  return {sv[0], sv[1]};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  using namespace aacher::bridge;
  if (size > kMaxInput) return -1;
  {
    const Loaded link = loaded_socket(data, size);
    Controller ctl;
    try {
      ctl.attach(link.near, 0.05);
      (void)ctl.modes();
      const ArmJoints q = ctl.joints();
      ctl.set_servo_mode(true);
      (void)ctl.move_joint(q, 1.0, 1.0);
      ctl.set_budget(0.05, "the fuzzer's budget");
      (void)ctl.servo_joint(q, 0.1, 0.05);
      (void)ctl.max_accelerations();
      ctl.set_watchdog("alive", 0.5, 2);
      ctl.feed_watchdog("alive", 1);
    } catch (const RpcError &) {
    }
    ctl.clear_budget();
    // Never throws: the answer found by its id among whatever is left.
    (void)ctl.stop(0.05, [](const std::string &) {});
  }
  const Loaded link = loaded_socket(data, size);
  StateStream stream;
  stream.attach(link.near, "state stream");
  try {
    (void)stream.pump(0.0);
  } catch (const RpcError &) {
  }
  return 0;
}
