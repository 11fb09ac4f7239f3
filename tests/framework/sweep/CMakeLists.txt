# `aacher sweep` and `aacher report` (framework/src/sweep/). The runner tests use a fake `aacher`
# (fake_aacher.sh); the end-to-end test uses the real binary and plugins and skips while they are not built.
configure_file(fake_aacher.sh ${CMAKE_CURRENT_BINARY_DIR}/fake_aacher.sh COPYONLY
               FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)

add_executable(test_sweep test_sweep.cpp test_report.cpp test_e2e.cpp)
target_link_libraries(test_sweep PRIVATE aacher_host GTest::gtest_main)
target_compile_definitions(test_sweep PRIVATE
  SWEEP_FAKE_AACHER="${CMAKE_CURRENT_BINARY_DIR}/fake_aacher.sh"
  AACHER_BINARY="$<TARGET_FILE:aacher>"
  AACHER_PLUGINS="${AACHER_PLUGIN_DIR}"
  AACHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(test_sweep TEST_PREFIX "sweep." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
