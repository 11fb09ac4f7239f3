# Tests of one run (framework/src/run/: the loop, rollouts, checkpoints, progress.csv), with their own small
# plugins, kept out of <build>/plugins so the host's normal scan never sees them.
if(NOT TARGET aacher_host)
  return()
endif()

aacher_add_plugin(exp_test_plugins test_plugins.cpp)
set_target_properties(exp_test_plugins PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/plugins)

add_executable(test_experiment test_experiment.cpp test_rollout_edges.cpp)
target_link_libraries(test_experiment PRIVATE aacher_host aacher_test_support GTest::gtest GTest::gtest_main)
add_dependencies(test_experiment exp_test_plugins)
set(_exp_defs
  EXP_TEST_PLUGIN="$<TARGET_FILE:exp_test_plugins>"
  EXP_TEST_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/work")
if(TARGET aacher)
  add_dependencies(test_experiment aacher)
  list(APPEND _exp_defs EXP_AACHER_BIN="$<TARGET_FILE:aacher>")
endif()
target_compile_definitions(test_experiment PRIVATE ${_exp_defs})
gtest_discover_tests(test_experiment TEST_PREFIX "experiment." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# The progress line: redrawn in place when stdout is a terminal (a pty), one line per epoch in a log file.
if(TARGET aacher AND TARGET plugin_pointmass)
  add_test(NAME experiment.progress_line
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/progress_line.sh $<TARGET_FILE:aacher> ${CMAKE_CURRENT_BINARY_DIR}/progress)
  set_tests_properties(experiment.progress_line PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
