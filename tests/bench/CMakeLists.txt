# Benchmarks: one Google Benchmark executable per bench_<name>.cpp in this folder (target bench_<name>).
find_package(benchmark REQUIRED)
file(GLOB _aacher_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${_aacher_bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE benchmark::benchmark)
endforeach()
# What each benchmark needs beyond Google Benchmark.
if(TARGET bench_update)
  target_link_libraries(bench_update PRIVATE aacher_learning)
endif()
if(TARGET bench_aubo_steps)  # owner: aubo helper. Loads the plugin as a host does.
  target_link_libraries(bench_aubo_steps PRIVATE aacher_sdk ${CMAKE_DL_LIBS})
  target_compile_definitions(bench_aubo_steps PRIVATE AUBO_PLUGIN="$<TARGET_FILE:simbody_aubo>")
  add_dependencies(bench_aubo_steps simbody_aubo)
endif()
