# Drawing episodes: the renderer of robots/, the render extension of bullet_fetch and simbody_aubo, `aacher render`.
if(NOT TARGET bullet_fetch OR NOT TARGET simbody_aubo)
  return()
endif()
add_executable(test_render test_render.cpp)
target_link_libraries(test_render PRIVATE aacher::robots aacher_test_support GTest::gmock GTest::gtest_main)
target_compile_definitions(test_render PRIVATE
  RENDER_FETCH_PLUGIN="$<TARGET_FILE:bullet_fetch>"
  RENDER_AUBO_PLUGIN="$<TARGET_FILE:simbody_aubo>"
  RENDER_POINTMASS_PLUGIN="${AACHER_PLUGIN_DIR}/pointmass.so"
  RENDER_AACHER_BIN="$<TARGET_FILE:aacher>"
  RENDER_CONFIGS="${PROJECT_SOURCE_DIR}/configs"
  RENDER_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_dependencies(test_render bullet_fetch simbody_aubo plugin_pointmass aacher agent_ddpg_her)
gtest_discover_tests(test_render TEST_PREFIX "render." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
