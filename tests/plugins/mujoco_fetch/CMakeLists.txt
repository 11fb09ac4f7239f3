# plugins/mujoco_fetch on a stand-in model: conformance (check-plugin) and its Python tests. Without MuJoCo one
# test says why and counts as skipped; without the Python module (e.g. the sanitizer tree) only check-plugin runs.
if(NOT TARGET plugin_mujoco_fetch)
  add_test(NAME mujoco.check_plugin COMMAND sh -c "echo 'skipped: MuJoCo not found (libmujoco-dev)'; exit 77")
  set_tests_properties(mujoco.check_plugin PROPERTIES SKIP_RETURN_CODE 77)
  return()
endif()
set(assets ${CMAKE_CURRENT_BINARY_DIR}/standin)
add_test(NAME mujoco.check_plugin COMMAND sh -c
  "mkdir -p ${assets} && for f in reach push slide pick_and_place; do cp ${CMAKE_CURRENT_SOURCE_DIR}/fetch_standin.xml ${assets}/$f.xml; done && $<TARGET_FILE:aacher> check-plugin ${AACHER_PLUGIN_DIR}/mujoco_fetch.so --set assets=${assets}")
if(TARGET aacher_python)
  add_test(NAME mujoco.fetch COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_mujoco_fetch.py -v)
  # Without AACHER_GYMNASIUM_FETCH, the default of `assets`: the tests set it where they need it.
  set_tests_properties(mujoco.fetch PROPERTIES ENVIRONMENT "PYTHONPATH=${AACHER_PYTHON_DIR}"
                                   ENVIRONMENT_MODIFICATION "AACHER_GYMNASIUM_FETCH=unset:")
endif()
