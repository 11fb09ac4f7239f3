# Tests of the host (framework/src/): loading and refusal (plugins/), config resolution and errors (config/), the
# CLI (cli/). One run (run/), sweeps (sweep/) and the Python module (python/) have their own folders.
# The fixture plugins (tests/fixtures/plugins) go to their own folder, never to <build>/plugins, so normal `aacher plugins` does not see them.
set(FW_TEST_PLUGIN_DIR ${CMAKE_CURRENT_BINARY_DIR}/test_plugins)
set(_fixtures ${PROJECT_SOURCE_DIR}/tests/fixtures/plugins)

aacher_add_plugin(test_good ${_fixtures}/good_plugin.cpp)
aacher_add_plugin(test_good_copy ${_fixtures}/good_plugin.cpp)  # same ids again: the first found wins
aacher_add_plugin(test_broken ${_fixtures}/broken_plugin.cpp)
aacher_add_plugin(test_wrong_abi ${_fixtures}/c_entries.c)
target_compile_definitions(test_wrong_abi PRIVATE TEST_VARIANT=1)
aacher_add_plugin(test_init_fails ${_fixtures}/c_entries.c)
target_compile_definitions(test_init_fails PRIVATE TEST_VARIANT=2)
aacher_add_plugin(test_bad_default ${_fixtures}/c_entries.c)
target_compile_definitions(test_bad_default PRIVATE TEST_VARIANT=3)
aacher_add_plugin(test_other_interface ${_fixtures}/c_entries.c)
target_compile_definitions(test_other_interface PRIVATE TEST_VARIANT=4)
aacher_add_plugin(test_counted ${_fixtures}/counted_plugin.c)
add_library(test_no_entry MODULE ${_fixtures}/no_entry.c)  # a plain library: no entry symbol
set_target_properties(test_no_entry PROPERTIES PREFIX "")

set(FW_TEST_PLUGINS test_good test_good_copy test_broken test_wrong_abi test_init_fails test_bad_default
    test_other_interface test_counted test_no_entry)
set_target_properties(${FW_TEST_PLUGINS} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${FW_TEST_PLUGIN_DIR})

add_executable(test_framework plugins/test_plugin_host.cpp config/test_config.cpp cli/test_cli.cpp)
target_include_directories(test_framework PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)  # run_command.hpp
target_link_libraries(test_framework PRIVATE aacher_host GTest::gtest_main)
add_dependencies(test_framework aacher agent_ddpg_her agent_aacher ${FW_TEST_PLUGINS})
target_compile_definitions(test_framework PRIVATE
  FW_TEST_PLUGIN_DIR="${FW_TEST_PLUGIN_DIR}"
  FW_AACHER_BIN="$<TARGET_FILE:aacher>"
  FW_GOOD="$<TARGET_FILE:test_good>"
  FW_GOOD_COPY="$<TARGET_FILE:test_good_copy>"
  FW_BROKEN="$<TARGET_FILE:test_broken>"
  FW_WRONG_ABI="$<TARGET_FILE:test_wrong_abi>"
  FW_INIT_FAILS="$<TARGET_FILE:test_init_fails>"
  FW_BAD_DEFAULT="$<TARGET_FILE:test_bad_default>"
  FW_NO_ENTRY="$<TARGET_FILE:test_no_entry>"
  FW_OTHER_INTERFACE="$<TARGET_FILE:test_other_interface>"
  FW_COUNTED="$<TARGET_FILE:test_counted>"
  FW_DDPG_HER="$<TARGET_FILE:agent_ddpg_her>"
  FW_AACHER_AGENT="$<TARGET_FILE:agent_aacher>"
  FW_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  FW_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}"
  FW_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}"
  FW_INSTALL_PYTHONDIR="${AACHER_INSTALL_PYTHONDIR}"
  FW_INSTALL_PLUGINDIR="${AACHER_INSTALL_PLUGINDIR}"
  FW_INSTALL_DATADIR="${AACHER_INSTALL_DATADIR}"
  AACHER_BUILD_PLUGIN_DIR="${AACHER_PLUGIN_DIR}"
  AACHER_SOURCE_PLUGIN_DIR="${PROJECT_SOURCE_DIR}/plugins")
gtest_discover_tests(test_framework TEST_PREFIX "framework." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)
