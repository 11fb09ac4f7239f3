#include "claims.hpp"

#include <aacher/plugin.hpp>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <set>

namespace aacher::bridge {
namespace {

struct Held {
  int fd;
  int users;  // instances of this process that claimed it
  pid_t pid;  // the process that took it
  std::string path;
};

std::string lock_dir() {
  const char *run = std::getenv("XDG_RUNTIME_DIR");
  struct stat st {};
  if (run && run[0] == '/' && ::stat(run, &st) == 0 && S_ISDIR(st.st_mode)) return run;
  return "/tmp";
}

std::mutex &process_mutex() {
  static std::mutex m;
  return m;
}

std::map<std::string, Held> &process_table() {
  static std::map<std::string, Held> t;
  return t;
}

std::mutex &arm_mutex() {
  static std::mutex m;
  return m;
}

std::set<std::string> &arm_set() {
  static std::set<std::string> s;
  return s;
}

}  // namespace

void ProcessClaims::acquire(const std::string &key, const std::string &file_name) {
  std::lock_guard<std::mutex> lock(process_mutex());
  auto &held = process_table();
  if (const auto it = held.find(key); it != held.end()) {
    if (it->second.pid == ::getpid()) {
      ++it->second.users;
      return;
    }
    ::close(it->second.fd);  // inherited over fork: the parent's claim, not this process's
    held.erase(it);
  }
  const std::string path = lock_dir() + "/" + file_name;
  const auto refuse = [&](const std::string &why) {
    return sdk::Error(AACHER_IO_ERROR, "reset: cannot claim the arm at " + key + ": lock file " + path + ": " + why);
  };
  for (int attempt = 0;; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd < 0) throw refuse(std::strerror(errno));
    struct stat opened {};
    if (::fstat(fd, &opened) != 0 || !S_ISREG(opened.st_mode)) {
      ::close(fd);
      throw refuse("not a regular file");
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      char pid[32] = "";
      const ssize_t n = ::pread(fd, pid, sizeof pid - 1, 0);
      pid[n > 0 ? n : 0] = 0;
      pid[std::strcspn(pid, "\n")] = 0;
      ::close(fd);
      if (e != EWOULDBLOCK) throw refuse(std::strerror(e));
      throw sdk::Error(AACHER_IO_ERROR, "reset: the arm at " + key + " is claimed by process " +
                                            (*pid ? std::string(pid) : std::string("(pid not yet written)")) +
                                            " (lock file " + path + "): one process drives an arm; mpirun, "
                                            "sweep --jobs N and Slurm arrays over a bridge config start several");
    }
    // The holder before may have removed the file after this open: the lock counts only on the file at the path.
    struct stat named {};
    if (::lstat(path.c_str(), &named) != 0 || named.st_ino != opened.st_ino || named.st_dev != opened.st_dev) {
      ::close(fd);
      if (attempt < 10) continue;
      throw refuse("replaced while it was being locked");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
      const int e = errno;
      ::close(fd);
      throw refuse(std::strerror(e));
    }
    held[key] = {fd, 1, ::getpid(), path};
    return;
  }
}

void ProcessClaims::release(const std::string &key) {
  std::lock_guard<std::mutex> lock(process_mutex());
  auto &held = process_table();
  const auto it = held.find(key);
  if (it == held.end() || it->second.pid != ::getpid() || --it->second.users > 0) return;
  ::unlink(it->second.path.c_str());  // while locked: a process waiting on this file then tries again
  ::close(it->second.fd);
  held.erase(it);
}

bool ArmClaims::claim(const std::string &key) {
  std::lock_guard<std::mutex> lock(arm_mutex());
  return arm_set().insert(key).second;
}

void ArmClaims::release(const std::string &key) {
  std::lock_guard<std::mutex> lock(arm_mutex());
  arm_set().erase(key);
}

}  // namespace aacher::bridge
