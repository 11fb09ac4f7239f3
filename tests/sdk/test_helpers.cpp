// The SDK's header-only helpers: the seeded stream (rng.hpp) and the file helpers (file_io.hpp).
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "aacher/file_io.hpp"
#include "aacher/rng.hpp"
#include "aacher/thread_pool.hpp"

namespace fs = std::filesystem;

TEST(Rng, MatchesTheReferenceAlgorithms) {
  // splitmix64 from 0 and xoshiro256** from the state {1, 2, 3, 4}: the published first outputs.
  EXPECT_EQ(aacher::splitmix64(0), 0xe220a8397b1dcdafull);
  aacher::Rng r;
  r.state = {1, 2, 3, 4};
  EXPECT_EQ(r.next(), 11520u);
  EXPECT_EQ(r.next(), 0u);
  EXPECT_EQ(r.next(), 1509978240u);
  EXPECT_EQ(r.next(), 1215971899390074240u);
}

TEST(Rng, SeedsGiveTheLearnersStreams) {
  // Outputs of the learning core's generator for these seeds, which checkpoints and results depend on.
  aacher::Rng a(42);
  EXPECT_EQ(a.next(), 1546998764402558742u);
  EXPECT_EQ(a.next(), 6990951692964543102u);
  EXPECT_EQ(a.next(), 12544586762248559009u);
  aacher::Rng b(2024);
  EXPECT_EQ(b.uniform(), 0x1.c90e2p-5f);
  EXPECT_EQ(b.uniform_double(), 0x1.906fe7dd14f42p-1);
  EXPECT_EQ(b.below(1000), 72u);
  EXPECT_EQ(b.normal(), 0x1.65c198p-4f);
}

TEST(Rng, ReseedRestartsAndRangesHold) {
  aacher::Rng a(5), b(6);
  const uint64_t first = a.next();
  EXPECT_NE(first, b.next());
  a.reseed(5);
  EXPECT_EQ(a.next(), first);
  double sum = 0;
  for (int i = 0; i < 20000; ++i) {
    const float u = a.uniform(-2.0f, 3.0f);
    ASSERT_GE(u, -2.0f);
    ASSERT_LT(u, 3.0f);
    ASSERT_LT(a.below(7), 7u);
    const double d = a.uniform_double();
    ASSERT_GE(d, 0.0);
    ASSERT_LT(d, 1.0);
    const float n = a.normal();
    ASSERT_TRUE(std::isfinite(n));
    sum += n;
  }
  EXPECT_LT(std::fabs(sum / 20000), 0.05);  // a standard normal's mean, within about 7 standard errors
}

TEST(FileIo, Fnv1a64) {
  EXPECT_EQ(aacher::fnv1a64("", 0), 0xcbf29ce484222325ull);
  EXPECT_EQ(aacher::fnv1a64("a", 1), 0xaf63dc4c8601ec8cull);  // the published FNV-1a 64 test vectors
  EXPECT_EQ(aacher::fnv1a64("foobar", 6), 0x85944171f73967e8ull);
  EXPECT_EQ(aacher::fnv1a64("bar", 3, aacher::fnv1a64("foo", 3)), 0x85944171f73967e8ull);  // in pieces
}

TEST(FileIo, WriteAtomicReadBack) {
  const fs::path dir = fs::temp_directory_path() / ("aacher_sdk_file_io_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "f.bin").string();
  const std::string data("a\0b\nc", 5);
  aacher::write_file_atomic(path, data);
  EXPECT_EQ(aacher::read_file(path), data);
  aacher::write_file_atomic(path, "new");  // replaces
  EXPECT_EQ(aacher::read_file(path), "new");
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  try {
    aacher::read_file((dir / "missing").string());
    ADD_FAILURE() << "no error for a missing file";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("cannot read '" + (dir / "missing").string() + "'"), std::string::npos)
        << e.what();
  }
  try {
    aacher::write_file_atomic((dir / "no_such_folder" / "f").string(), "x");
    ADD_FAILURE() << "no error for a missing folder";
  } catch (const std::runtime_error &e) {
    EXPECT_NE(std::string(e.what()).find("cannot write '" + (dir / "no_such_folder" / "f").string() + "'"),
              std::string::npos)
        << e.what();
  }
  // A rename that fails (the target is a non-empty folder) leaves no temporary file behind.
  fs::create_directories(dir / "taken" / "x");
  EXPECT_THROW(aacher::write_file_atomic((dir / "taken").string(), "x"), std::runtime_error);
  std::vector<std::string> left;
  for (const auto &e : fs::directory_iterator(dir)) left.push_back(e.path().filename().string());
  std::sort(left.begin(), left.end());
  EXPECT_EQ(left, (std::vector<std::string>{"f.bin", "taken"}));
  fs::remove_all(dir);
}

// A link or a file planted where the old code put its temporary file (PATH.tmp, a fixed name: in a folder others
// can write to, a link there redirected the write) is neither followed nor overwritten; and two writers of one
// file never share a temporary file (with one fixed name, one writer's rename found the file gone).
TEST(FileIo, WriteAtomicNeverFollowsOrSharesItsTemporaryFile) {
  const fs::path dir = fs::temp_directory_path() / ("aacher_sdk_file_io_tmp_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "f").string();
  aacher::write_file_atomic((dir / "victim").string(), "keep");
  fs::create_symlink(dir / "victim", path + ".tmp");
  aacher::write_file_atomic(path, "new");
  EXPECT_EQ(aacher::read_file(path), "new");
  EXPECT_EQ(aacher::read_file((dir / "victim").string()), "keep");
  EXPECT_TRUE(fs::is_symlink(path + ".tmp"));
  fs::remove(path + ".tmp");
  aacher::write_file_atomic(path + ".tmp", "another writer's");
  aacher::write_file_atomic(path, "newer");
  EXPECT_EQ(aacher::read_file(path), "newer");
  EXPECT_EQ(aacher::read_file(path + ".tmp"), "another writer's");

  const std::string a(1 << 16, 'a'), b(1 << 16, 'b');
  std::atomic<int> errors{0};
  auto writer = [&](const std::string &text) {
    for (int k = 0; k < 40; ++k) try {
        aacher::write_file_atomic(path, text);
      } catch (const std::exception &) {
        ++errors;
      }
  };
  std::thread t1(writer, a), t2(writer, b);
  t1.join();
  t2.join();
  EXPECT_EQ(errors.load(), 0);
  const std::string last = aacher::read_file(path);
  EXPECT_TRUE(last == a || last == b) << last.size() << " bytes";
  size_t files = 0;
  for (const auto &e : fs::directory_iterator(dir)) files += e.path().filename().string() != "f" ? 1 : 0;
  EXPECT_EQ(files, 2u);  // victim and f.tmp: no temporary file left
  fs::remove_all(dir);
}

TEST(ThreadPool, RunsEveryTaskOnce) {
  for (unsigned threads : {1u, 2u, 3u}) {
    aacher::ThreadPool pool(threads);
    EXPECT_EQ(pool.size(), threads);
    for (size_t n : {size_t(0), size_t(1), size_t(2), size_t(7), size_t(1000)}) {
      std::vector<std::atomic<int>> hits(n);
      for (int rep = 0; rep < 20; ++rep) pool.run(n, [&](size_t i) { hits[i]++; });
      for (size_t i = 0; i < n; ++i) EXPECT_EQ(hits[i].load(), 20) << "threads " << threads << " n " << n << " i " << i;
    }
  }
}
