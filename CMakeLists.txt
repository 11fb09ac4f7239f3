cmake_minimum_required(VERSION 3.25)
project(aacher VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(AACHER_NATIVE "Optimise for this machine's CPU (-march=native); OFF gives portable binaries" ON)
option(AACHER_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(AACHER_BUILD_TESTS "Build the tests" ON)
option(AACHER_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(AACHER_FUZZ "Also build the libFuzzer targets of tests/fuzz, with ASan and UBSan (clang only)" OFF)

add_compile_options(-Wall -Wextra)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_C_FLAGS_RELEASE "-O3 -DNDEBUG")
if(AACHER_NATIVE)
  add_compile_options(-march=native)
endif()
if(AACHER_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "AACHER_FUZZ needs clang (e.g. -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14)")
  endif()
  set(AACHER_SANITIZE ON)  # the fuzz targets always run under ASan and UBSan
endif()
if(AACHER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")  # clang links the runtime into executables only
    set(AACHER_SDK_ALLOW_UNDEFINED ON)
  endif()
endif()

# The installed layout (GNU), relative to the prefix. The host and the plugins find each other and their data from
# their own files through these, so an installed tree works wherever it is installed (cmake/install.cmake).
include(GNUInstallDirs)
set(AACHER_INSTALL_PLUGINDIR ${CMAKE_INSTALL_LIBDIR}/aacher/plugins)
set(AACHER_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/aacher)
set(AACHER_INSTALL_PYTHONDIR lib/python3/dist-packages CACHE STRING
    "the Python package's folder, relative to the prefix")
foreach(dir CMAKE_INSTALL_BINDIR CMAKE_INSTALL_LIBDIR CMAKE_INSTALL_DATADIR AACHER_INSTALL_PYTHONDIR)
  if(IS_ABSOLUTE "${${dir}}")
    message(FATAL_ERROR "${dir} is '${${dir}}': it must be relative to the prefix (the installed tree finds its "
                        "files relative to its own)")
  endif()
endforeach()

# Every plugin the project builds lands here; the host scans this folder.
set(AACHER_PLUGIN_DIR ${CMAKE_BINARY_DIR}/plugins)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${AACHER_PLUGIN_DIR})
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_subdirectory(sdk)
add_subdirectory(robots)
add_subdirectory(agents)
add_subdirectory(environments)
add_subdirectory(framework)
add_subdirectory(plugins ${CMAKE_BINARY_DIR}/plugin-projects)  # keep <build>/plugins for the .so files alone
include(cmake/install.cmake)
if(AACHER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
elseif(AACHER_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
