find_package(GTest REQUIRED)
include(GoogleTest)
# One folder per area, each with its own CMakeLists.txt: the tests of a source folder under its path (README.md).
foreach(area support sdk framework framework/run agents robots environments/bullet_fetch environments/aubo
             environments/simbody_aubo environments/aubo_bridge plugins/pointmass learning bench framework/sweep mpi
             framework/sweep/slurm framework/python render plugins/mujoco_fetch install fuzz docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
