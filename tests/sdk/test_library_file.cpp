// sdk::library_file() and this_library_file(): the file of the library or program that holds the code, symlinks
// resolved, however it was loaded or started.
#include <gtest/gtest.h>

#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "aacher/plugin.hpp"

namespace fs = std::filesystem;

TEST(LibraryFile, InAProgramIsTheProgram) {
  EXPECT_EQ(aacher::sdk::this_library_file(), fs::canonical("/proc/self/exe").string());
  EXPECT_EQ(aacher::sdk::library_file(nullptr), "");
  int on_the_stack = 0;
  EXPECT_EQ(aacher::sdk::library_file(&on_the_stack), "");  // no library holds it
}

TEST(LibraryFile, InALibraryIsThatLibraryEvenThroughASymlinkAndARelativePath) {
  const fs::path dir = fs::temp_directory_path() / ("aacher_library_file_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  fs::create_symlink(SDK_WHERE_LIBRARY, dir / "link.so");
  const fs::path cwd = fs::current_path();
  fs::current_path(dir);
  void *h = dlopen("./link.so", RTLD_NOW | RTLD_LOCAL);
  fs::current_path(cwd);
  ASSERT_NE(h, nullptr) << dlerror();
  auto where = reinterpret_cast<const char *(*)()>(dlsym(h, "sdk_test_library_file"));
  ASSERT_NE(where, nullptr);
  EXPECT_EQ(std::string(where()), fs::canonical(SDK_WHERE_LIBRARY).string());
  EXPECT_EQ(aacher::sdk::library_file(reinterpret_cast<const void *>(where)), fs::canonical(SDK_WHERE_LIBRARY).string());
  fs::remove_all(dir);
}
