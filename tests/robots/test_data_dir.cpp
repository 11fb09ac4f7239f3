// Where plugins and programs find the robot descriptions (robots/src/data_dir.cpp): an installed tree's
// share/aacher from their own file, else the source tree; relative settings from the working directory first.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "aacher/robots/data_dir.hpp"

namespace fs = std::filesystem;
using aacher::robots::data_dir;
using aacher::robots::data_file;

namespace {

class DataDir : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("aacher_data_dir_" + std::to_string(getpid()));
    fs::remove_all(root_);
    prefix_ = root_ / "opt" / "aacher";
    data_ = prefix_ / RB_INSTALL_DATADIR;
    fs::create_directories(data_ / "robots" / "fetch");
    std::ofstream(data_ / "robots" / "fetch" / "fetch.urdf") << "<robot name='x'/>";
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_, prefix_, data_;
};

}  // namespace

TEST_F(DataDir, AnInstalledPluginOrProgramFindsTheDataOfItsPrefix) {
  EXPECT_EQ(data_dir((prefix_ / RB_INSTALL_PLUGINDIR / "bullet_fetch.so").string()), data_.string());
  EXPECT_EQ(data_dir((prefix_ / RB_INSTALL_BINDIR / "aubo_emulator").string()), data_.string());
}

TEST_F(DataDir, ElsewhereItIsTheSourceTree) {
  EXPECT_EQ(data_dir(RB_BUILD_PLUGIN "/bullet_fetch.so"), RB_SOURCE_DIR);  // a build tree's plugin
  EXPECT_EQ(data_dir((root_ / "bullet_fetch.so").string()), RB_SOURCE_DIR);
  // An installed layout without its data folder is not taken for one.
  fs::remove_all(data_ / "robots");
  EXPECT_EQ(data_dir((prefix_ / RB_INSTALL_PLUGINDIR / "bullet_fetch.so").string()), RB_SOURCE_DIR);
  EXPECT_EQ(data_dir(""), RB_SOURCE_DIR);
}

TEST_F(DataDir, RelativeSettingsTryTheWorkingDirectoryThenTheDataFolder) {
  const std::string plugin = (prefix_ / RB_INSTALL_PLUGINDIR / "bullet_fetch.so").string();
  const fs::path cwd = fs::current_path();
  const fs::path work = root_ / "project";
  fs::create_directories(work / "robots" / "fetch");
  fs::current_path(work);
  EXPECT_EQ(data_file("robots/fetch/fetch.urdf", plugin), (data_ / "robots/fetch/fetch.urdf").string());
  EXPECT_EQ(data_file("robots/missing.urdf", plugin), "robots/missing.urdf");  // the error names it as given
  std::ofstream(work / "robots" / "fetch" / "fetch.urdf") << "<robot name='mine'/>";
  EXPECT_EQ(data_file("robots/fetch/fetch.urdf", plugin), "robots/fetch/fetch.urdf");  // the user's own file
  fs::current_path(cwd);
  EXPECT_EQ(data_file("/abs/fetch.urdf", plugin), "/abs/fetch.urdf");
  EXPECT_EQ(data_file("", plugin), "");
}
