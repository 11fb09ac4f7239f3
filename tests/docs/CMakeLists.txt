# The tables docs/results.md publishes from runs, rerun with `aacher report` on docs/runs (no training: seconds),
# and the checker's own test on a run written here.
find_package(Python3 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  add_test(NAME docs.results_tables COMMAND sh -c "echo 'skipped: no Python 3 interpreter'; exit 77")
  set_tests_properties(docs.results_tables PROPERTIES SKIP_RETURN_CODE 77 LABELS docs)
  return()
endif()
add_test(NAME docs.results_tables
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_doc_tables.py --aacher $<TARGET_FILE:aacher>
                 docs/results.md
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
add_test(NAME docs.check_doc_tables
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_check_doc_tables.py -v)
set_tests_properties(docs.results_tables docs.check_doc_tables PROPERTIES LABELS docs TIMEOUT 120
                     ENVIRONMENT "AACHER_BIN=$<TARGET_FILE:aacher>;AACHER_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
