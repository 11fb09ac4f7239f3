# `aacher sweep --slurm` on a real single-node Slurm that the test starts and stops itself (cluster.sh), with the
# real binary and the PointMass plugin. Skipped, saying why, where slurm-wlm or munge is not installed.
if(NOT TARGET aacher OR NOT TARGET plugin_pointmass)
  return()
endif()
add_test(NAME slurm.sweep_cancel_resume_report
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep.sh $<TARGET_FILE:aacher> ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(slurm.sweep_cancel_resume_report PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
