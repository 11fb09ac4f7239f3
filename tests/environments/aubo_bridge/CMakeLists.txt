# The AUBO hardware bridge against its controller emulator. Names: bridge.*
if(TARGET aubo_bridge AND TARGET aubo_emulator)
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(test_bridge test_bridge.cpp ${PROJECT_SOURCE_DIR}/environments/aubo_bridge/rpc.cpp
                             ${PROJECT_SOURCE_DIR}/environments/aubo_bridge/controller.cpp)
  target_include_directories(test_bridge PRIVATE ${PROJECT_SOURCE_DIR}/environments/aubo_bridge)
  target_link_libraries(test_bridge PRIVATE aacher_test_support aubo_capsules nlohmann_json::nlohmann_json GTest::gtest_main
                                            Threads::Threads ${CMAKE_DL_LIBS})
  # SLACK_SCALE: the sanitizers slow every call, so the timing bounds' slack is three times as large there.
  # BRIDGE_TEST_SANITIZED: their runtime provides operator new, which one test replaces otherwise.
  target_compile_definitions(test_bridge PRIVATE BRIDGE_PLUGIN="$<TARGET_FILE:aubo_bridge>"
                                                 AUBO_EMULATOR="$<TARGET_FILE:aubo_emulator>"
                                                 SLACK_SCALE=$<IF:$<BOOL:${AACHER_SANITIZE}>,3,1>
                                                 BRIDGE_TEST_SANITIZED=$<BOOL:${AACHER_SANITIZE}>
                                                 AACHER_AUBO_URDF="${AACHER_AUBO_URDF}")
  add_dependencies(test_bridge aubo_bridge aubo_emulator)
  # 60 s is plenty in Release; a test that starts several emulators took longer under ASan on a loaded machine
  gtest_discover_tests(test_bridge TEST_PREFIX "bridge." DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

  if(TARGET aacher)
    # The sanitizer tree runs everything several times slower; its limits are wider.
    if(AACHER_SANITIZE)
      set(_bridge_check_timeout 900)
      set(_bridge_hardware_timeout 240)
    else()
      set(_bridge_check_timeout 300)
      set(_bridge_hardware_timeout 90)
    endif()
    add_test(NAME bridge.check_plugin
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_plugin.sh $<TARGET_FILE:aubo_emulator>
                     $<TARGET_FILE:aacher> $<TARGET_FILE:aubo_bridge> $<IF:$<BOOL:${AACHER_SANITIZE}>,400,120>)
    # 32 s in Release; under ASan a create (the URDF's meshes, the capsule fit) takes about 0.85 s, so
    # create_destroy_x50 alone took 42 s, and over twice that on a loaded machine
    set_tests_properties(bridge.check_plugin PROPERTIES TIMEOUT ${_bridge_check_timeout})
    # needs the aacher agent plugin; the host finds it in <build>/plugins like the bridge
    add_test(NAME bridge.train_and_eval_on_emulator
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_on_bridge.sh $<TARGET_FILE:aubo_emulator>
                     $<TARGET_FILE:aacher> ${PROJECT_SOURCE_DIR}/configs/aubo_bridge_eval.yaml)
    set_tests_properties(bridge.train_and_eval_on_emulator PROPERTIES TIMEOUT 120)
    add_test(NAME bridge.sigterm_stops_the_arm
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sigterm_on_bridge.sh $<TARGET_FILE:aubo_emulator>
                     $<TARGET_FILE:aacher> ${PROJECT_SOURCE_DIR}/configs/aubo_bridge_eval.yaml
                     $<IF:$<BOOL:${AACHER_SANITIZE}>,3,1>)
    set_tests_properties(bridge.sigterm_stops_the_arm PROPERTIES TIMEOUT 120)
    # The config's hardware section (Simbody + the bridge on the emulator) and sim checkpoints on the bridge;
    # they need simbody_aubo and the agent plugins in <build>/plugins.
    if(TARGET simbody_aubo)
      foreach(mode each_epoch end share skip_failed stop_persists mismatch sim_checkpoint transfer)
        add_test(NAME bridge.hardware_${mode}
                 COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/hardware_modes.sh ${mode} $<TARGET_FILE:aubo_emulator>
                         $<TARGET_FILE:aacher> ${PROJECT_SOURCE_DIR}/configs)
        set_tests_properties(bridge.hardware_${mode} PROPERTIES TIMEOUT ${_bridge_hardware_timeout})
      endforeach()
      # mostly Simbody training: 187 s alone on this shared, loaded machine; over 240 s in a full ctest -j2
      set_tests_properties(bridge.hardware_transfer PROPERTIES TIMEOUT 600 LABELS slow)
    endif()
  endif()
endif()
