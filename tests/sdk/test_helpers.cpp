// The SDK's header-only helpers: the seeded stream (rng.hpp), the file helpers (file_io.hpp), the thread pool
// (thread_pool.hpp) and the Fetch observation (fetch_observation.hpp).
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "aacher/fetch_observation.hpp"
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

// Gymnasium-Robotics' rotations.mat2euler on these matrices (quat2mat of the quaternions in the comments, and
// euler2mat of (0.3, pi/2, -0.4), where cos(pitch) is below its 4 eps), printed by its rotations.py.
TEST(FetchObservation, Mat2EulerMatchesGymnasiumRobotics) {
  struct Case {
    double R[9], euler[3];
  };
  const Case cases[] = {
      {{0.7955112219451372, -0.5685785536159601, -0.2094763092269327, 0.3291770573566085, 0.6957605985037407,
        -0.6384039900249376, 0.5087281795511222, 0.4389027431421446, 0.740648379052369},  // quat (0.9 0.3 -0.2 0.25)
       {0.7113925168006869, -0.21103935585679903, 0.6205459579575329}},
      {{0.5641025641025641, -0.7435897435897436, 0.35897435897435903, -0.4871794871794872, 0.05128205128205132,
        0.8717948717948718, -0.6666666666666667, -0.6666666666666667, -0.33333333333333326},  // (0.5 -0.6 0.4 0.1)
       {-1.9359977765830696, 0.36716877638838, 0.9218007677983957}},
      {{-0.28000000000000025, 0.96, 0.0, 0.96, 0.28, 0.0, 0.0, 0.0, -1.0},  // (0 0.6 0.8 0): pi about (0.6, 0.8, 0)
       {-3.141592653589793, 0.0, -1.8545904360032246}},
      {{5.639871990625563e-17, 2.384499632187786e-17, 1.0, -0.09983341664682821, 0.9950041652780257,
        -1.8095393758558692e-17, -0.9950041652780257, -0.09983341664682821, 5.849748867581718e-17},
       {0.0, 1.5707963267948966, -0.10000000000000006}},
  };
  for (const Case &c : cases) {
    double e[3];
    aacher::sdk::mat2euler(c.R, e);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(e[k], c.euler[k], 1e-14) << "angle " << k << " of R[0] = " << c.R[0];
  }
}

// R = Rx(a) Ry(b) Rz(c) gives back (a, b, c) for a, c in (-pi, pi) and b in (-pi/2, pi/2).
TEST(FetchObservation, Mat2EulerInvertsRxRyRz) {
  using M = std::array<double, 9>;
  auto mul = [](const M &x, const M &y) {
    M z{};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < 3; ++k) z[3 * r + c] += x[3 * r + k] * y[3 * k + c];
    return z;
  };
  aacher::Rng rng(4);
  for (int i = 0; i < 200; ++i) {
    const double a = rng.uniform(-3.1, 3.1), b = rng.uniform(-1.5, 1.5), c = rng.uniform(-3.1, 3.1);
    const M rx = {1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)};
    const M ry = {std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b)};
    const M rz = {std::cos(c), -std::sin(c), 0, std::sin(c), std::cos(c), 0, 0, 0, 1};
    const M R = mul(mul(rx, ry), rz);
    double e[3];
    aacher::sdk::mat2euler(R.data(), e);
    EXPECT_NEAR(e[0], a, 1e-9);
    EXPECT_NEAR(e[1], b, 1e-9);
    EXPECT_NEAR(e[2], c, 1e-9);
  }
}

// Every slot of fetch_env.py's observation, with and without an object.
TEST(FetchObservation, WritesGymnasiumRoboticsLayout) {
  aacher::sdk::FetchState s;
  const double grip[3] = {1.1, 0.7, 0.5}, gv[3] = {0.25, -0.5, 1.0}, obj[3] = {1.3, 0.9, 0.42};
  const double ov[3] = {2.0, 1.5, -0.25}, ow[3] = {3.0, -4.0, 5.0}, fq[2] = {0.01, 0.02}, fqd[2] = {0.5, -0.25};
  std::copy(grip, grip + 3, s.grip_pos);
  std::copy(gv, gv + 3, s.grip_velp);
  std::copy(obj, obj + 3, s.object_pos);
  std::copy(ov, ov + 3, s.object_velp);
  std::copy(ow, ow + 3, s.object_velr);
  std::copy(fq, fq + 2, s.finger_q);
  std::copy(fqd, fqd + 2, s.finger_qd);
  const double yaw = 0.5;  // about z: Euler (0, 0, 0.5)
  const double R[9] = {std::cos(yaw), -std::sin(yaw), 0, std::sin(yaw), std::cos(yaw), 0, 0, 0, 1};
  std::copy(R, R + 9, s.object_rot);
  const double dt = 0.04;
  std::vector<float> o(aacher::sdk::kFetchObservationDim, NAN);
  float ag[3];
  aacher::sdk::write_fetch_observation(s, true, dt, o.data(), ag);
  const std::vector<double> want = {
      1.1, 0.7, 0.5,                                            // grip_pos
      1.3, 0.9, 0.42,                                           // object_pos
      1.3 - 1.1, 0.9 - 0.7, 0.42 - 0.5,                         // object_rel_pos
      0.01, 0.02,                                               // gripper_state
      0, 0, 0.5,                                                // object_rot
      2.0 * dt - 0.25 * dt, 1.5 * dt + 0.5 * dt, -0.25 * dt - 1.0 * dt,  // object_velp - grip_velp
      3.0 * dt, -4.0 * dt, 5.0 * dt,                            // object_velr
      0.25 * dt, -0.5 * dt, 1.0 * dt,                           // grip_velp
      0.5 * dt, -0.25 * dt};                                    // gripper_vel
  ASSERT_EQ(want.size(), o.size());
  for (size_t k = 0; k < o.size(); ++k) EXPECT_FLOAT_EQ(o[k], float(want[k])) << "observation[" << k << "]";
  for (int k = 0; k < 3; ++k) EXPECT_EQ(ag[k], float(obj[k]));

  std::vector<float> reach(aacher::sdk::kFetchReachObservationDim + 1, NAN);  // one more: nothing written there
  aacher::sdk::write_fetch_observation(s, false, dt, reach.data(), ag);
  const std::vector<double> want_reach = {1.1,      0.7,       0.5,      0.01,     0.02,
                                          0.25 * dt, -0.5 * dt, 1.0 * dt, 0.5 * dt, -0.25 * dt};
  for (size_t k = 0; k < want_reach.size(); ++k)
    EXPECT_FLOAT_EQ(reach[k], float(want_reach[k])) << "reach[" << k << "]";
  EXPECT_TRUE(std::isnan(reach.back()));
  for (int k = 0; k < 3; ++k) EXPECT_EQ(ag[k], float(grip[k]));
}
