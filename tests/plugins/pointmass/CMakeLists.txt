# The SDK's plain-C example plugin (plugins/pointmass), loaded as the host loads it. Names: sdk.PointMass.*, with
# the SDK's own tests.
add_executable(test_pointmass test_pointmass.cpp)
target_link_libraries(test_pointmass PRIVATE aacher_test_support GTest::gtest_main)
target_compile_definitions(test_pointmass PRIVATE AACHER_POINTMASS_SO="${AACHER_PLUGIN_DIR}/pointmass.so")
add_dependencies(test_pointmass plugin_pointmass)
gtest_discover_tests(test_pointmass TEST_PREFIX "sdk." DISCOVERY_TIMEOUT 60)
