// Drawing episodes: the software renderer (robots/), the render extension of the Fetch and AUBO plugins, and
// `aacher render` writing GIF and MP4 files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "aacher/render.h"
#include "aacher/robots/render.hpp"
#include "plugin_support.hpp"
#include "run_command.hpp"

using ::testing::HasSubstr;
namespace fs = std::filesystem;

namespace {

using Image = std::vector<uint8_t>;

std::array<int, 3> pixel(const Image &img, uint32_t width, uint32_t x, uint32_t y) {
  const size_t i = (size_t(y) * width + x) * 3;
  return {img[i], img[i + 1], img[i + 2]};
}

size_t distinct_colours(const Image &img) {
  std::set<uint32_t> seen;
  for (size_t i = 0; i + 2 < img.size(); i += 3) seen.insert(uint32_t(img[i]) << 16 | uint32_t(img[i + 1]) << 8 | img[i + 2]);
  return seen.size();
}

// Pixels of the goal marker's pure red.
size_t red_pixels(const Image &img) {
  size_t n = 0;
  for (size_t i = 0; i + 2 < img.size(); i += 3) n += img[i] > 90 && img[i + 1] < 30 && img[i + 2] < 30;
  return n;
}

// ---------------------------------------------------------------------------------------------------------
// The renderer.

aacher::robots::Camera camera_on_origin() {
  aacher::robots::Camera c;
  c.lookat = Eigen::Vector3d::Zero();
  c.distance = 2;
  c.azimuth = 90;  // looking along +y
  c.elevation = -20;
  return c;
}

Image draw(const aacher::robots::RenderList &list, uint32_t w, uint32_t h) {
  Image img(size_t(w) * h * 3 + 8, 0xAB);  // 8 guard bytes past the picture
  list.draw(camera_on_origin(), w, h, img.data());
  for (size_t k = 0; k < 8; ++k) EXPECT_EQ(img[size_t(w) * h * 3 + k], 0xAB) << "written past the picture";
  img.resize(size_t(w) * h * 3);
  return img;
}

TEST(Raster, ShapeAtTheCentreAndTheNearerOneInFront) {
  aacher::robots::RenderList list;
  list.box(Eigen::Isometry3d::Identity(), Eigen::Vector3d::Constant(0.2), {1, 0, 0});
  Image img = draw(list, 64, 48);
  const auto centre = pixel(img, 64, 32, 24), corner = pixel(img, 64, 0, 0);
  EXPECT_GT(centre[0], 2 * centre[1]) << "the red box is at the centre";
  EXPECT_GT(corner[2], corner[0]) << "the corner is sky";
  // A green sphere between the camera (at -y) and the box hides the box's centre.
  list.sphere(Eigen::Vector3d(0, -0.6, 0.2), 0.15, {0, 1, 0});
  img = draw(list, 64, 48);
  const auto front = pixel(img, 64, 32, 24);
  EXPECT_GT(front[1], 2 * front[0]) << "the nearer sphere is drawn over the box";
  EXPECT_EQ(img, draw(list, 64, 48)) << "the same list draws the same bytes";
}

TEST(Raster, FloorBehindTheCameraIsClippedAndShadowsFallOnIt) {
  aacher::robots::RenderList floor;
  // 10 m across, so it passes under and behind the camera: the near-plane clip keeps only what is in front.
  floor.floor(Eigen::Vector3d(0, 0, -0.3), 5, 0.5, {0.6f, 0.6f, 0.6f}, {0.5f, 0.5f, 0.5f});
  const Image bare = draw(floor, 80, 60);
  const auto bottom = pixel(bare, 80, 40, 59);
  EXPECT_NEAR(bottom[0], bottom[2], 3) << "the bottom row is grey floor, not sky";
  aacher::robots::RenderList lit = floor;
  lit.sphere(Eigen::Vector3d(0, 0, 0.1), 0.15, {1, 0, 0});
  const Image with_ball = draw(lit, 80, 60);
  size_t shadowed = 0;  // floor pixels (grey in both) that got darker
  for (size_t i = 0; i < bare.size(); i += 3) {
    const bool grey = std::abs(int(with_ball[i]) - int(with_ball[i + 2])) < 4;
    shadowed += grey && with_ball[i] + 20 < bare[i];
  }
  EXPECT_GT(shadowed, 10u) << "the ball casts a shadow on the floor";
}

// ---------------------------------------------------------------------------------------------------------
// The plugins' render extension.

// One env instance with its buffers.
class Env {
 public:
  Env(const std::string &plugin, const std::string &id, const test_support::Overrides &settings = {})
      : instance_(test_support::library(plugin), id, settings),
        action_(size_t(env_->spec(env_)->action.shape[0]), 0.0f) {}

  const aacher_render *render_table() const {
    return static_cast<const aacher_render *>(env_->get_extension(env_, AACHER_RENDER_EXTENSION));
  }
  void reset(uint64_t seed) { ASSERT_EQ(env_->reset(env_, seed, ptrs_.data()), AACHER_OK) << env_->last_error(env_); }
  // A step with every action element at `a`.
  void step(float a) {
    std::fill(action_.begin(), action_.end(), a);
    aacher_step_result r{};
    ASSERT_EQ(env_->step(env_, action_.data(), ptrs_.data(), &r), AACHER_OK) << env_->last_error(env_);
  }
  aacher_status render(uint32_t w, uint32_t h, Image &img) {
    img.assign(size_t(w) * h * 3, 0);
    return render_table()->render(env_, w, h, img.data());
  }
  Image frame(uint32_t w = 96, uint32_t h = 72) {
    Image img;
    EXPECT_EQ(render(w, h, img), AACHER_OK) << env_->last_error(env_);
    return img;
  }
  std::string error() const { return env_->last_error(env_); }

 private:
  test_support::EnvInstance instance_;
  aacher_env *const env_ = instance_.env;
  const std::vector<float *> &ptrs_ = instance_.pointers;
  std::vector<float> action_;
};

// What every renderable env must do: the size asked for, not blank, the goal marker visible, a new picture
// after steps, the same pictures for the same seed and actions, bad sizes refused.
void check_renders(const std::string &plugin, const std::string &id, double step_seconds) {
  SCOPED_TRACE(id);
  Env env(plugin, id);
  const aacher_render *table = env.render_table();
  ASSERT_NE(table, nullptr) << id << " offers no render extension";
  EXPECT_DOUBLE_EQ(table->step_seconds, step_seconds);
  Image img;
  EXPECT_NE(env.render(32, 24, img), AACHER_OK) << "render before the first reset";
  EXPECT_THAT(env.error(), HasSubstr("reset"));

  env.reset(1);  // a seed whose goal is in view in every task (at some seeds the arm or the box hides it)
  EXPECT_EQ(table->render(nullptr, 8, 8, nullptr), AACHER_INVALID_ARGUMENT);
  const Image start = env.frame();
  ASSERT_EQ(start.size(), size_t(96) * 72 * 3);
  EXPECT_GT(distinct_colours(start), 50u) << "a blank or nearly blank picture";
  EXPECT_GT(red_pixels(env.frame(240, 240)), 3u) << "no goal marker";  // a few pixels across at this size
  for (int k = 0; k < 10; ++k) env.step(0.8f);
  const Image later = env.frame();
  EXPECT_NE(start, later) << "the picture did not change after 10 steps";

  Env again(plugin, id);
  again.reset(1);
  EXPECT_EQ(again.frame(), start) << "the same seed draws another picture";
  for (int k = 0; k < 10; ++k) again.step(0.8f);
  EXPECT_EQ(again.frame(), later) << "the same seed and actions draw another picture";
  EXPECT_EQ(again.frame(), later) << "drawing changed the state";

  EXPECT_EQ(env.frame(1, 1).size(), 3u);
  EXPECT_EQ(env.frame(200, 30).size(), size_t(200) * 30 * 3);
  for (auto [w, h] : {std::pair{0u, 10u}, std::pair{10u, 0u}, std::pair{4097u, 10u}}) {
    Image bad;
    EXPECT_EQ(env.render(w, h, bad), AACHER_INVALID_ARGUMENT) << w << "x" << h;
    EXPECT_THAT(env.error(), HasSubstr("size"));
  }
}

TEST(FetchRender, EveryTaskDraws) {
  for (const char *id : {"FetchReach", "FetchPush", "FetchSlide", "FetchPickAndPlace"})
    check_renders(RENDER_FETCH_PLUGIN, id, 0.04);
}

TEST(AuboRender, BothTasksDraw) {
  check_renders(RENDER_AUBO_PLUGIN, "AuboReach", 0.1);
  check_renders(RENDER_AUBO_PLUGIN, "AuboReachFixed", 0.1);
}

TEST(PointMassRender, OffersNoRenderExtension) {
  Env env(RENDER_POINTMASS_PLUGIN, "PointMass");
  EXPECT_EQ(env.render_table(), nullptr);
}

// ---------------------------------------------------------------------------------------------------------
// `aacher render`.

CliRun aacher(const std::string &args, const std::string &env = "") {
  const std::string cmd = env + " '" RENDER_AACHER_BIN "' " + args + " 2>&1";
  return run_command(cmd);
}

// A tiny training run (one cycle, one batch) of `config` into TMP/name: a checkpoint to draw.
std::string train_tiny(const std::string &config, const std::string &name) {
  const std::string dir = std::string(RENDER_TMP_DIR) + "/" + name;
  fs::remove_all(dir);
  const CliRun r = aacher("train " RENDER_CONFIGS "/" + config + " --run-dir " + dir +
                          " --set train.epochs=1 --set train.cycles=1 --set train.batches_per_cycle=1"
                          " --set train.test_episodes=1 --set agent.hidden=16 --set agent.buffer_size=10000");
  EXPECT_EQ(r.code, 0) << r.out;
  return dir;
}

std::string slurp(const std::string &path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A GIF's logical screen size and image count, walking its blocks (GIF89a spec).
struct GifInfo {
  std::string error;  // "" when the file parsed to its trailer
  int width = 0, height = 0, frames = 0;
};

GifInfo read_gif(const std::string &b) {
  GifInfo g;
  auto byte = [&](size_t i) { return i < b.size() ? static_cast<uint8_t>(b[i]) : uint8_t(0); };
  if (b.size() < 13 || (b.compare(0, 6, "GIF89a") != 0 && b.compare(0, 6, "GIF87a") != 0)) {
    g.error = "no GIF header";
    return g;
  }
  g.width = byte(6) | byte(7) << 8;
  g.height = byte(8) | byte(9) << 8;
  size_t p = 13;
  if (byte(10) & 0x80) p += 3u << ((byte(10) & 7) + 1);  // global colour table
  auto skip_sub_blocks = [&] {
    while (p < b.size() && byte(p) != 0) p += 1 + byte(p);
    ++p;
  };
  while (p < b.size()) {
    const uint8_t kind = byte(p++);
    if (kind == 0x3B) return g;  // trailer
    if (kind == 0x21) {          // extension: label, then sub-blocks
      ++p;
      skip_sub_blocks();
    } else if (kind == 0x2C) {  // image: descriptor, optional local table, LZW size, sub-blocks
      const uint8_t flags = byte(p + 8);
      p += 9;
      if (flags & 0x80) p += 3u << ((flags & 7) + 1);
      ++p;
      skip_sub_blocks();
      ++g.frames;
    } else {
      g.error = "unknown block " + std::to_string(kind) + " at byte " + std::to_string(p - 1);
      return g;
    }
  }
  g.error = "no trailer";
  return g;
}

bool have_ffmpeg() { return std::system("command -v ffmpeg > /dev/null 2>&1") == 0; }

TEST(RenderCommand, ClearErrors) {
  const std::string pm = train_tiny("pointmass.yaml", "pointmass");
  const std::string out = std::string(RENDER_TMP_DIR) + "/pm.gif";
  CliRun r = aacher("render " + pm + "/config.yaml --checkpoint " + pm + " --out " + out);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("env 'PointMass' (plugin pointmass) cannot be drawn"));
  EXPECT_THAT(r.out, HasSubstr("'aacher.render/1'"));
  EXPECT_FALSE(fs::exists(out));

  r = aacher("render " + pm + "/config.yaml --checkpoint " + pm + " --out " + std::string(RENDER_TMP_DIR) + "/x.png");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("must end in .gif or .mp4"));
  r = aacher("render " + pm + "/config.yaml --checkpoint " + pm + " --out /no/such/folder/x.gif");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("does not exist"));
  r = aacher("render " + pm + "/config.yaml --checkpoint " + pm + " --size 640 --out " + out);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--size 640: give WIDTHxHEIGHT"));
  EXPECT_EQ(aacher("render " + pm + "/config.yaml --checkpoint " + pm).code, 2) << "--out is required";

  // A drawable env, but no ffmpeg on PATH: said before anything is drawn, and no file is left.
  const std::string reach = train_tiny("fetch_reach_ddpg_her.yaml", "reach_no_ffmpeg");
  const std::string gif = std::string(RENDER_TMP_DIR) + "/no_ffmpeg.gif";
  r = aacher("render " + reach + "/config.yaml --checkpoint " + reach + " --out " + gif, "PATH=/nonexistent");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("ffmpeg is not installed (not found on PATH)"));
  EXPECT_THAT(r.out, HasSubstr("install the Debian package ffmpeg"));
  EXPECT_FALSE(fs::exists(gif));
  EXPECT_FALSE(fs::exists(gif + ".partial"));
}

TEST(RenderCommand, WritesGifAndMp4) {
  if (!have_ffmpeg()) GTEST_SKIP() << "ffmpeg is not installed (Debian package ffmpeg): no video to check";
  const std::string reach = train_tiny("fetch_reach_ddpg_her.yaml", "reach");
  const std::string base = "render " + reach + "/config.yaml --checkpoint " + reach + " --episodes 2 --size 64x48 ";
  const std::string gif = std::string(RENDER_TMP_DIR) + "/reach.gif";
  CliRun r = aacher(base + "--out " + gif);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("102 frames of 64x48 at 25 fps, 2 episodes"));
  const GifInfo g = read_gif(slurp(gif));
  EXPECT_EQ(g.error, "");
  EXPECT_EQ(g.width, 64);
  EXPECT_EQ(g.height, 48);
  EXPECT_EQ(g.frames, 2 * 51) << "one frame after each reset and each of the 50 steps";
  EXPECT_FALSE(fs::exists(gif + ".partial"));

  // The same seed draws the same file; another seed another one.
  const std::string again = std::string(RENDER_TMP_DIR) + "/reach_again.gif";
  ASSERT_EQ(aacher(base + "--out " + again).code, 0);
  EXPECT_EQ(slurp(gif), slurp(again));
  ASSERT_EQ(aacher(base + "--seed 12345 --out " + again).code, 0);
  EXPECT_NE(slurp(gif), slurp(again));

  const std::string mp4 = std::string(RENDER_TMP_DIR) + "/reach.mp4";
  r = aacher("render " + reach + "/config.yaml --checkpoint " + reach + " --size 65x49 --out " + mp4);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string m = slurp(mp4);
  ASSERT_GT(m.size(), 12u);
  EXPECT_EQ(m.substr(4, 4), "ftyp") << "an MP4 starts with its ftyp box";
}

}  // namespace
