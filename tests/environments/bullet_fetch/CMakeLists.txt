# bullet_fetch tests. The plugin is loaded with dlopen, not through the host.
if(NOT TARGET bullet_fetch)
  return()
endif()
add_executable(test_fetch test_fetch.cpp)
target_link_libraries(test_fetch PRIVATE aacher_test_support GTest::gtest_main Threads::Threads)
target_compile_definitions(test_fetch PRIVATE BULLET_FETCH_PLUGIN="$<TARGET_FILE:bullet_fetch>")
add_dependencies(test_fetch bullet_fetch)
gtest_discover_tests(test_fetch TEST_PREFIX "fetch." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120)
