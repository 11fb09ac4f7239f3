// File helpers for plugins and the host: read a whole file, replace a file atomically, hash bytes (FNV-1a 64).
//
// Header-only C++17 on POSIX. Errors throw std::runtime_error naming the file and the system's reason; inside a
// plugin built with plugin.hpp that becomes AACHER_ERROR and last_error() at the C boundary (throw
// aacher::sdk::Error(AACHER_IO_ERROR, ...) yourself for another status).
#ifndef AACHER_FILE_IO_HPP
#define AACHER_FILE_IO_HPP

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>

namespace aacher {

// FNV-1a, 64 bit, of n bytes. Pass the previous result as `h` to hash data in pieces.
inline constexpr uint64_t kFnv1a64Offset = 0xcbf29ce484222325ull;
inline uint64_t fnv1a64(const void *data, size_t n, uint64_t h = kFnv1a64Offset) {
  const auto *p = static_cast<const unsigned char *>(data);
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

// The whole file as bytes. Throws std::runtime_error("cannot read 'PATH': reason").
inline std::string read_file(const std::string &path) {
  std::FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) throw std::runtime_error("cannot read '" + path + "': " + std::strerror(errno));
  std::string data;
  char buf[1 << 16];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, got);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw std::runtime_error("cannot read '" + path + "': read error");
  return data;
}

// Replaces `path` with n bytes so that a crash or a kill leaves either the old file or the new one, never a part:
// writes a temporary file of a fresh name beside it (PATH.<pid>.<number>.tmp, created with O_CREAT | O_EXCL |
// O_NOFOLLOW, so a file or link planted there is never followed or overwritten, and two writers never share one),
// fsyncs it, renames it over PATH, then fsyncs the folder so the rename itself is durable. On an error the
// temporary file is removed and std::runtime_error names the file and the reason.
inline void write_file_atomic(const std::string &path, const void *data, size_t n) {
  static std::atomic<uint64_t> counter{0};
  std::string tmp;
  int fd = -1;
  for (int attempt = 0; fd < 0; ++attempt) {
    const uint64_t salt =
        uint64_t(std::chrono::steady_clock::now().time_since_epoch().count()) * 0x9e3779b97f4a7c15ull +
        counter.fetch_add(1);
    char name[48];
    std::snprintf(name, sizeof name, ".%ld.%016llx.tmp", static_cast<long>(::getpid()),
                  static_cast<unsigned long long>(salt));
    tmp = path + name;
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd < 0 && (errno != EEXIST || attempt >= 100))
      throw std::runtime_error("cannot write '" + path + "': cannot create the temporary file '" + tmp +
                               "': " + std::strerror(errno));
  }
  auto fail = [&](const std::string &what) {
    const std::string reason = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw std::runtime_error(what + ": " + reason);
  };
  const char *p = static_cast<const char *>(data);
  for (size_t done = 0; done < n;) {
    const ssize_t w = ::write(fd, p + done, n - done);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0) {
      const int e = errno;
      ::close(fd);
      errno = e;
      fail("cannot write '" + tmp + "'");
    }
    done += static_cast<size_t>(w);
  }
  const bool synced = ::fsync(fd) == 0;
  if (::close(fd) != 0 || !synced) fail("cannot write '" + tmp + "'");
  if (::rename(tmp.c_str(), path.c_str()) != 0) fail("cannot rename '" + tmp + "' to '" + path + "'");
  const size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {  // best effort: the rename has happened either way
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

inline void write_file_atomic(const std::string &path, const std::string &data) {
  write_file_atomic(path, data.data(), data.size());
}

}  // namespace aacher

#endif
