# The installed tree and the .deb, with the build tree moved out of the way (install_tree.sh). RUN_SERIAL: while it
# runs no other test can use the build tree. 93-114 s on this project's 2-core VM beside other builds (load 12-19),
# 30 s of it CPU, most of the rest cpack's dpkg-shlibdeps waiting. The script stops its steps at 1200 s, a minute
# before ctest's TIMEOUT, so it always puts the build tree back.
add_test(NAME install.tree_and_deb
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_tree.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          $<IF:$<TARGET_EXISTS:aacher_python>,1,0> 1200)
set_tests_properties(install.tree_and_deb PROPERTIES LABELS install RUN_SERIAL ON TIMEOUT 1260)
