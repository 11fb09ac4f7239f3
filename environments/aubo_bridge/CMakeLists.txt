# aubo_bridge.so: AuboReach and AuboReachFixed on an AUBO controller over JSON-RPC. No physics engine: the
# collision check is the capsule model of environments/aubo on the robot model.
find_package(nlohmann_json 3 REQUIRED)

# arcs.hpp, the controller's protocol (ports, modes, return codes), for the bridge and the emulator that answers it.
add_library(aubo_arcs INTERFACE)
target_include_directories(aubo_arcs INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

aacher_add_plugin(aubo_bridge bridge.cpp checks.cpp claims.cpp controller.cpp rpc.cpp settings.cpp watchdogs.cpp)
target_link_libraries(aubo_bridge PRIVATE aubo_reach aubo_capsules nlohmann_json::nlohmann_json)
