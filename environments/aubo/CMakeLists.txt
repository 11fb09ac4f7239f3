# The AUBO-i5 pieces that simbody_aubo, aubo_bridge and the controller emulator share:
#   aubo_reach     the AuboReach task (header only)
#   aubo_capsules  the capsule collision model, on the robot model alone (no physics engine)
#   aubo_sim       the arm in Simbody
add_library(aubo_reach INTERFACE)
target_include_directories(aubo_reach INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aubo_reach INTERFACE aacher_sdk)

# The description in the source tree, for the tests (the plugins find theirs with default_urdf()).
set(AACHER_AUBO_URDF ${AACHER_ROBOTS_DIR}/aubo_i5/aubo_i5.urdf CACHE INTERNAL "the AUBO-i5 URDF of the source tree")
add_library(aubo_capsules STATIC capsules.cpp)
set_target_properties(aubo_capsules PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(aubo_capsules PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aubo_capsules PUBLIC aacher::robots PRIVATE aacher_sdk)

find_package(Simbody REQUIRED CONFIG)
add_library(aubo_sim STATIC aubo_sim.cpp)
# Simbody 3.7's headers do not compile as C++20 (its index types' operator== become ambiguous with C++20's
# reversed comparisons), so the one file that includes them is C++17. Its interface is plain C++17 too.
set_target_properties(aubo_sim PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_STANDARD 17)
# Debian built Simbody without NDEBUG and some of its classes change layout with it (StateImpl.h): a file that
# includes its headers must not define NDEBUG either, or the inline code disagrees with the library's.
target_compile_options(aubo_sim PRIVATE -UNDEBUG)
if(AACHER_SANITIZE)  # GCC 12 flags Simbody's own Mat/Vec casts under the sanitisers (headers, not our code)
  target_compile_options(aubo_sim PRIVATE -Wno-array-bounds)
endif()
target_include_directories(aubo_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Debian's SimbodyConfig.cmake defines the imported targets SimTKsimbody, SimTKmath, SimTKcommon.
target_link_libraries(aubo_sim PUBLIC aubo_capsules aacher::robots PRIVATE SimTKsimbody SimTKmath SimTKcommon)
