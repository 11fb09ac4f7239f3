# Built like any third-party plugin: against the installed (or build-tree) SDK alone.
#   cmake -S plugins/pointmass -B build-pm -DAacherSDK_DIR=<prefix>/lib/cmake/AacherSDK && cmake --build build-pm
cmake_minimum_required(VERSION 3.17)
project(aacher_pointmass C)
find_package(AacherSDK 1 REQUIRED)
aacher_add_plugin(pointmass pointmass.c)
target_compile_options(pointmass PRIVATE -Wall -Wextra -pedantic)
set_target_properties(pointmass PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_link_libraries(pointmass PRIVATE m)
