// One driver per arm (README.md, "One driver per arm"): across processes and among the instances of one process.
#pragma once

#include <string>

namespace aacher::bridge {

// One arm, one driver across processes (mpirun, sweep --jobs N and Slurm arrays over a bridge config start
// several): an exclusive flock on the lock file aacher-aubo-HOST-PORT.lock in $XDG_RUNTIME_DIR (when that is an
// absolute path of a folder) or /tmp, opened without following links, mode 0600, holding the holder's pid. Taken
// at the first reset of an instance in this process, held until the last such instance is destroyed (between
// episodes too), so a second process is refused at its first reset. The kernel drops it when the holder dies,
// however it dies; the holder that releases it removes the file.
class ProcessClaims {
 public:
  // Counts one more instance of this process on the arm `key` ("host:port"); the first takes the lock on
  // file_name. Throws sdk::Error naming the holder's pid or why the lock file cannot be used.
  static void acquire(const std::string &key, const std::string &file_name);
  // One instance fewer; the last one removes the file and drops the lock.
  static void release(const std::string &key);
};

// Within one process, one episode at a time per arm: the controllers ("host:port") that an instance of this
// process is running an episode on. The host steps several env instances at once when
// train.episodes_per_cycle > 1; two of them servoing one arm would interleave their set-points, so the second
// reset is refused instead.
class ArmClaims {
 public:
  static bool claim(const std::string &key);  // false: another instance holds it
  static void release(const std::string &key);
};

}  // namespace aacher::bridge
