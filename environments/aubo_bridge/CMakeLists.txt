# The AUBO hardware bridge (env plugin `aubo_bridge`) and its controller emulator `aubo_emulator` (owner: bridge
# helper). The plugin needs only nlohmann-json and POSIX sockets; the emulator reuses the Simbody arm `aubo_sim`.
find_package(nlohmann_json 3 REQUIRED)

aacher_add_plugin(aubo_bridge bridge.cpp rpc.cpp)
target_include_directories(aubo_bridge PRIVATE ${PROJECT_SOURCE_DIR}/environments/common)
target_link_libraries(aubo_bridge PRIVATE nlohmann_json::nlohmann_json)

if(TARGET aubo_sim)
  add_executable(aubo_emulator emulator.cpp rpc.cpp)
  target_link_libraries(aubo_emulator PRIVATE aubo_sim aacher_sdk nlohmann_json::nlohmann_json)
  target_compile_definitions(aubo_emulator PRIVATE AACHER_AUBO_URDF="${AACHER_AUBO_URDF}")
  set_target_properties(aubo_emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endif()
