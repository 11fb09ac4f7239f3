# Built like any third-party plugin: against the installed (or build-tree) SDK alone, plus MuJoCo (Debian's
# libmujoco-dev).
#   cmake -S plugins/mujoco_fetch -B build-mj -DAacherSDK_DIR=<prefix>/lib/cmake/AacherSDK && cmake --build build-mj
cmake_minimum_required(VERSION 3.17)
project(aacher_mujoco_fetch CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(AacherSDK 1 REQUIRED)
# Not find_package(mujoco): Debian 12's mujocoConfig.cmake names an include folder the package does not ship.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
aacher_add_plugin(mujoco_fetch mujoco_fetch.cpp)
target_compile_options(mujoco_fetch PRIVATE -Wall -Wextra)
target_include_directories(mujoco_fetch SYSTEM PRIVATE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(mujoco_fetch PRIVATE ${MUJOCO_LIBRARY})
