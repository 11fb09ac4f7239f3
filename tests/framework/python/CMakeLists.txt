# The Python module's tests, run with the Python it was built for (Debian's python3) and PYTHONPATH set to it.
# Without the module (no pybind11, NumPy or Python headers) one test says why and counts as skipped.
if(NOT TARGET aacher_python)
  add_test(NAME python.module COMMAND sh -c "echo 'skipped: ${AACHER_PYTHON_SKIPPED}'; exit 77")
  set_tests_properties(python.module PROPERTIES SKIP_RETURN_CODE 77)
  return()
endif()
# terminal_and_close uses the run tests' plugins (tests/framework/run), named by EXP_TEST_PLUGIN.
foreach(name goal_env errors agent_loop checkpoint_eval threads gym gym_ids pick_and_place_lift slide_outcomes
             grasp_under_noise fetch_arm_response obs_stats terminal_and_close)
  add_test(NAME python.${name} COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_${name}.py -v)
  set_tests_properties(python.${name} PROPERTIES
    ENVIRONMENT "PYTHONPATH=${AACHER_PYTHON_DIR};AACHER_BIN=$<TARGET_FILE:aacher>;EXP_TEST_PLUGIN=$<$<TARGET_EXISTS:exp_test_plugins>:$<TARGET_FILE:exp_test_plugins>>"
    SKIP_RETURN_CODE 77)
endforeach()
