# aubo_emulator: an AUBO controller on loopback for the bridge's tests, the arm simulated by aubo_sim.
find_package(nlohmann_json 3 REQUIRED)
add_executable(aubo_emulator main.cpp emulator.cpp)
# aubo_arcs: the protocol it answers, the bridge's (environments/aubo_bridge/arcs.hpp)
target_link_libraries(aubo_emulator PRIVATE aubo_sim aubo_arcs nlohmann_json::nlohmann_json)
set_target_properties(aubo_emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
