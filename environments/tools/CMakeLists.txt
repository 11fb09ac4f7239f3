# Programs that are not plugins, one folder each.
if(TARGET aubo_arcs)  # the emulator answers the bridge's protocol (aubo_bridge/arcs.hpp)
  add_subdirectory(aubo_emulator)
endif()
