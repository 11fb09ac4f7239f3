# aacher_add_plugin(NAME src...) (CMake >= 3.17) builds a loadable plugin `NAME.so` that exports only aacher_plugin_entry.
function(aacher_add_plugin name)
  add_library(${name} MODULE ${ARGN})
  if(TARGET aacher_sdk)
    target_link_libraries(${name} PRIVATE aacher_sdk)
  else()
    target_link_libraries(${name} PRIVATE AacherSDK::sdk)
  endif()
  set_target_properties(${name} PROPERTIES
    PREFIX ""
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  if(NOT APPLE)
    target_link_options(${name} PRIVATE "LINKER:--version-script=${CMAKE_CURRENT_FUNCTION_LIST_DIR}/plugin.map")
    # Off only where clang's sanitizer runtime lives in the executable, not in the plugin.
    if(NOT AACHER_SDK_ALLOW_UNDEFINED)
      target_link_options(${name} PRIVATE "LINKER:--no-undefined")
    endif()
  endif()
endfunction()
