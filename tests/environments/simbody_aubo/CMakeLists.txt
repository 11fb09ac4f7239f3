# The AuboReach plugin of environments/simbody_aubo/ through its C ABI. Names: aubo.*
add_executable(test_aubo_env test_aubo_env.cpp)
target_link_libraries(test_aubo_env PRIVATE aacher_test_support GTest::gtest_main Threads::Threads)
target_compile_definitions(test_aubo_env PRIVATE AUBO_PLUGIN="$<TARGET_FILE:simbody_aubo>"
                                                 AACHER_AUBO_URDF="${AACHER_AUBO_URDF}")
add_dependencies(test_aubo_env simbody_aubo)
gtest_discover_tests(test_aubo_env TEST_PREFIX "aubo." DISCOVERY_TIMEOUT 30)
