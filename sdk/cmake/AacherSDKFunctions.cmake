# aacher_add_plugin(NAME src...) builds a loadable plugin `NAME.so` that exports only aacher_plugin_entry.
set(_AACHER_SDK_FUNCTIONS_DIR "${CMAKE_CURRENT_LIST_DIR}")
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
    target_link_options(${name} PRIVATE
      "LINKER:--version-script=${_AACHER_SDK_FUNCTIONS_DIR}/plugin.map" "LINKER:--no-undefined")
  endif()
endfunction()
