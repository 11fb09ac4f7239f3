# The AUBO-i5 models of environments/aubo/: the Simbody arm (aubo_sim) and the capsule model (aubo_capsules).
# Names: aubo.*
add_executable(test_aubo_sim test_aubo_sim.cpp)
target_link_libraries(test_aubo_sim PRIVATE aubo_sim GTest::gtest_main)
target_compile_definitions(test_aubo_sim PRIVATE AACHER_AUBO_URDF="${AACHER_AUBO_URDF}")
gtest_discover_tests(test_aubo_sim TEST_PREFIX "aubo." DISCOVERY_TIMEOUT 30)

add_executable(test_aubo_capsules test_aubo_capsules.cpp)
target_link_libraries(test_aubo_capsules PRIVATE aubo_sim aubo_capsules GTest::gtest_main)
gtest_discover_tests(test_aubo_capsules TEST_PREFIX "aubo." DISCOVERY_TIMEOUT 30)
