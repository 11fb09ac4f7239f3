# Tests of the learning core and the agent plugins. Test names: agents.<Suite>.<Case>.
add_executable(test_agents_core test_core.cpp)
target_link_libraries(test_agents_core PRIVATE aacher_learning GTest::gtest_main)
gtest_discover_tests(test_agents_core TEST_PREFIX "agents." DISCOVERY_TIMEOUT 30)

# The kernels against a naive reference, including the AVX-512 tile code run on two AVX2 registers: built for
# AVX2 (its tests skip on a CPU without it) and reaching into the core's private kernel headers.
add_executable(test_agents_kernels test_kernels.cpp)
target_include_directories(test_agents_kernels PRIVATE ${PROJECT_SOURCE_DIR}/agents/core/src)
target_compile_options(test_agents_kernels PRIVATE -mavx2 -mfma)
target_link_libraries(test_agents_kernels PRIVATE aacher_learning GTest::gtest_main)
gtest_discover_tests(test_agents_kernels TEST_PREFIX "agents." DISCOVERY_TIMEOUT 30)

# The plugin tests dlopen the built libraries, as the host does.
foreach(t plugin learning)
  add_executable(test_agents_${t} test_${t}.cpp)
  target_include_directories(test_agents_${t} PRIVATE ${PROJECT_SOURCE_DIR}/agents/core/include)
  target_link_libraries(test_agents_${t} PRIVATE aacher_test_support GTest::gtest_main)
  target_compile_definitions(test_agents_${t} PRIVATE
    AGENT_DDPG_HER_PATH="$<TARGET_FILE:agent_ddpg_her>" AGENT_AACHER_PATH="$<TARGET_FILE:agent_aacher>")
  add_dependencies(test_agents_${t} agent_ddpg_her agent_aacher)
endforeach()
gtest_discover_tests(test_agents_plugin TEST_PREFIX "agents." DISCOVERY_TIMEOUT 30)
gtest_discover_tests(test_agents_learning TEST_PREFIX "agents." DISCOVERY_TIMEOUT 30 PROPERTIES LABELS slow TIMEOUT 300)
