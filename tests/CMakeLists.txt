find_package(GTest REQUIRED)
include(GoogleTest)
# One folder per area; each owns its CMakeLists.txt.
foreach(area sdk framework experiment agents robots fetch aubo bridge learning bench sweep mpi slurm python render mujoco
             install fuzz docs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
