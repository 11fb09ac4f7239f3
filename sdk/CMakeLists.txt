# The SDK: headers only, plus the CMake package `AacherSDK` for out-of-tree plugins.
add_library(aacher_sdk INTERFACE)
add_library(AacherSDK::sdk ALIAS aacher_sdk)
target_include_directories(aacher_sdk INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(aacher_sdk INTERFACE c_std_99)

include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/AacherSDKFunctions.cmake)

# Build-tree package: find_package(AacherSDK) with AacherSDK_DIR=<build>/sdk uses the source headers.
set(AACHER_SDK_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include)
set(AACHER_SDK_CMAKE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
configure_file(cmake/AacherSDKConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/AacherSDKConfig.cmake @ONLY)
configure_file(cmake/AacherSDKConfigVersion.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/AacherSDKConfigVersion.cmake @ONLY)

# Install-tree package.
include(GNUInstallDirs)
install(DIRECTORY include/aacher DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT sdk)
file(RELATIVE_PATH AACHER_SDK_PREFIX_REL "/p/${CMAKE_INSTALL_LIBDIR}/cmake/AacherSDK" "/p")
set(AACHER_SDK_INCLUDE_DIR "\${PACKAGE_PREFIX_DIR}/${CMAKE_INSTALL_INCLUDEDIR}")
set(AACHER_SDK_CMAKE_DIR "\${CMAKE_CURRENT_LIST_DIR}")
configure_file(cmake/AacherSDKConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/install/AacherSDKConfig.cmake @ONLY)
install(FILES
  ${CMAKE_CURRENT_BINARY_DIR}/install/AacherSDKConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/AacherSDKConfigVersion.cmake
  cmake/AacherSDKFunctions.cmake
  cmake/plugin.map
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/AacherSDK COMPONENT sdk)
install(FILES ABI.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/sdk COMPONENT sdk)
