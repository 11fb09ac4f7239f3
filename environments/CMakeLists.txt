# Env plugins, one folder each.
foreach(env bullet_fetch simbody_aubo aubo_bridge)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${env}/CMakeLists.txt)
    add_subdirectory(${env})
  endif()
endforeach()
