# The host: plugin discovery/loading, config resolution, the conformance checker, the experiment loop, and the
# `aacher` CLI. It knows plugins only through sdk/ headers and dlopen: it links no agent and no env.
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)

# The host's sources by concern, one folder each (docs/design.md, Layout); cli/ is the binary's.
set(AACHER_HOST_SOURCES
  src/common/log.cpp
  src/common/suggest.cpp
  src/common/text.cpp
  src/common/programs.cpp
  src/common/layout.cpp
  src/plugins/plugin_host.cpp
  src/plugins/plugins_json.cpp
  src/plugins/schema.cpp
  src/plugins/settings_store.cpp
  src/plugins/check_plugin.cpp
  src/plugins/env_checks.cpp
  src/plugins/agent_checks.cpp
  src/config/settings.cpp
  src/config/overrides.cpp
  src/config/config.cpp
  src/run/train_config.cpp
  src/run/rollout.cpp
  src/run/interrupt.cpp
  src/run/workers.cpp
  src/run/session.cpp
  src/run/test_episodes.cpp
  src/run/run_folder.cpp
  src/run/train.cpp
  src/run/overlap.cpp
  src/run/eval.cpp
  src/run/render.cpp
  src/run/video.cpp
  src/run/checkpoint.cpp
  src/run/progress.cpp
  src/sweep/plan.cpp
  src/sweep/child.cpp
  src/sweep/scheduler.cpp
  src/sweep/record.cpp
  src/sweep/slurm.cpp
  src/sweep/status.cpp
  src/sweep/reference.cpp
  src/sweep/report_data.cpp
  src/sweep/report.cpp
  src/sweep/plots.cpp)
add_library(aacher_host STATIC ${AACHER_HOST_SOURCES})
target_include_directories(aacher_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(aacher_host PUBLIC aacher_sdk yaml-cpp nlohmann_json::nlohmann_json CLI11::CLI11
                      spdlog::spdlog fmt::fmt ${CMAKE_DL_LIBS} Threads::Threads)
target_compile_definitions(aacher_host PUBLIC AACHER_VERSION="${PROJECT_VERSION}")
# common/layout.cpp: the installed layout relative to the prefix, and where a build tree keeps its plugins and data.
target_compile_definitions(aacher_host PRIVATE
  AACHER_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}"
  AACHER_INSTALL_PYTHONDIR="${AACHER_INSTALL_PYTHONDIR}"
  AACHER_INSTALL_PLUGINDIR="${AACHER_INSTALL_PLUGINDIR}"
  AACHER_INSTALL_DATADIR="${AACHER_INSTALL_DATADIR}"
  AACHER_INSTALL_MPI_LIBRARY="${CMAKE_INSTALL_LIBDIR}/aacher/libaacher_mpi.so"
  AACHER_BUILD_PLUGIN_DIR="${AACHER_PLUGIN_DIR}"
  AACHER_SOURCE_PLUGIN_DIR="${PROJECT_SOURCE_DIR}/plugins"
  AACHER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(aacher src/cli/main.cpp src/cli/plugins_command.cpp src/cli/run_commands.cpp)
target_link_libraries(aacher PRIVATE aacher_host)
set_target_properties(aacher PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
install(TARGETS aacher RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

add_subdirectory(mpi)
add_subdirectory(python)
