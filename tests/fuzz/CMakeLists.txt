# Coverage-guided fuzzing with libFuzzer (README.md here): one target per parser of outside bytes, each with a seed
# corpus in corpus/<name>/. Built only in a clang tree configured with -DAACHER_FUZZ=ON (scripts/check-sanitizers.sh
# builds one, with ASan and UBSan); there fuzz.<name> runs each target for a fixed number of inputs.
if(NOT AACHER_FUZZ)
  return()
endif()
set(_fuzz_targets config urdf rpc checkpoint slurm)
# Inputs per target in CTest: 2-25 s each under ASan on one core of the 2-core development VM.
set(_fuzz_runs_config 4000)
set(_fuzz_runs_urdf 4000)
set(_fuzz_runs_rpc 20000)
set(_fuzz_runs_checkpoint 20000)
set(_fuzz_runs_slurm 20000)

find_package(nlohmann_json 3 REQUIRED)
# libFuzzer's coverage in the targets and the libraries whose parsers they reach (not in the rest of the tree).
foreach(lib aacher_host aacher_robots aacher_learning aubo_capsules)
  set_property(TARGET ${lib} APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endforeach()
foreach(t ${_fuzz_targets})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer-no-link)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_config PRIVATE aacher_host)
target_compile_definitions(fuzz_config PRIVATE AACHER_FUZZ_PLUGIN_DIR="${AACHER_PLUGIN_DIR}")
add_dependencies(fuzz_config plugin_pointmass agent_ddpg_her)
target_link_libraries(fuzz_urdf PRIVATE aacher::robots)
target_sources(fuzz_rpc PRIVATE ${PROJECT_SOURCE_DIR}/environments/aubo_bridge/rpc.cpp
                                ${PROJECT_SOURCE_DIR}/environments/aubo_bridge/controller.cpp)
target_include_directories(fuzz_rpc PRIVATE ${PROJECT_SOURCE_DIR}/environments/aubo_bridge)
target_link_libraries(fuzz_rpc PRIVATE aubo_capsules nlohmann_json::nlohmann_json)
target_link_libraries(fuzz_checkpoint PRIVATE aacher_learning)
target_link_libraries(fuzz_slurm PRIVATE aacher_host)
target_include_directories(fuzz_slurm PRIVATE ${PROJECT_SOURCE_DIR}/tests/framework/sweep)  # slurm_script_check.hpp
foreach(t ${_fuzz_targets})
  add_test(NAME fuzz.${t} COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzz.sh $<TARGET_FILE:fuzz_${t}>
                                     ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_BINARY_DIR}/work/${t}
                                     ${_fuzz_runs_${t}})
  set_tests_properties(fuzz.${t} PROPERTIES LABELS fuzz TIMEOUT 600)
endforeach()
