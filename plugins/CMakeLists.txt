# The plugins here are third-party style: each is its own CMake project built against the build-tree SDK
# package only (never against project targets), then dropped into the host's plugin folder.
include(ExternalProject)
set(plugins pointmass)
# mujoco_fetch needs MuJoCo (Debian's libmujoco-dev); without it the plugin and its tests are left out.
find_path(AACHER_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(AACHER_MUJOCO_LIBRARY mujoco)
if(AACHER_MUJOCO_INCLUDE_DIR AND AACHER_MUJOCO_LIBRARY)
  list(APPEND plugins mujoco_fetch)
else()
  message(STATUS "MuJoCo not found (libmujoco-dev): plugins/mujoco_fetch is not built")
endif()
foreach(p ${plugins})
  ExternalProject_Add(plugin_${p}
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/${p}
    BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/${p}
    CMAKE_ARGS -DAacherSDK_DIR=${PROJECT_BINARY_DIR}/sdk
               -DCMAKE_BUILD_TYPE=${CMAKE_BUILD_TYPE}
               -DCMAKE_C_COMPILER=${CMAKE_C_COMPILER}
               -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
               -DCMAKE_LIBRARY_OUTPUT_DIRECTORY=${AACHER_PLUGIN_DIR}
    BUILD_ALWAYS ON
    INSTALL_COMMAND "")
endforeach()
