// A library that says where it is, through the SDK's this_library_file(), for test_sdk.
#include "aacher/plugin.hpp"

extern "C" __attribute__((visibility("default"))) const char *sdk_test_library_file() {
  static const std::string file = aacher::sdk::this_library_file();
  return file.c_str();
}
