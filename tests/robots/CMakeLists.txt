# Tests of the URDF loader and of where the descriptions are found (robots/).
add_executable(test_robots_loader test_loader.cpp test_data_dir.cpp)
target_link_libraries(test_robots_loader PRIVATE aacher::robots GTest::gtest_main)
target_compile_definitions(test_robots_loader PRIVATE
  AACHER_ROBOTS_DIR="${AACHER_ROBOTS_DIR}"
  RB_INSTALL_PLUGINDIR="${AACHER_INSTALL_PLUGINDIR}"
  RB_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}"
  RB_INSTALL_DATADIR="${AACHER_INSTALL_DATADIR}"
  RB_BUILD_PLUGIN="${AACHER_PLUGIN_DIR}"
  RB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_robots_loader TEST_PREFIX "robots." DISCOVERY_TIMEOUT 30)
