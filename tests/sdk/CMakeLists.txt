# The public headers compile as strict C99 and C11 (a build failure here is the test).
add_library(sdk_c99_check OBJECT c_headers.c)
target_link_libraries(sdk_c99_check PRIVATE aacher_sdk)
set_target_properties(sdk_c99_check PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(sdk_c99_check PRIVATE -pedantic -Werror)

# A library that reports its own file (sdk::this_library_file), kept out of <build>/plugins.
add_library(sdk_where_library MODULE where/where_library.cpp)
target_link_libraries(sdk_where_library PRIVATE aacher_sdk)
set_target_properties(sdk_where_library PROPERTIES CXX_VISIBILITY_PRESET hidden
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/where)

add_executable(test_sdk test_cpp_helper.cpp test_helpers.cpp test_library_file.cpp)
target_link_libraries(test_sdk PRIVATE aacher_sdk GTest::gtest_main ${CMAKE_DL_LIBS})
target_compile_definitions(test_sdk PRIVATE SDK_WHERE_LIBRARY="$<TARGET_FILE:sdk_where_library>")
add_dependencies(test_sdk sdk_where_library)
gtest_discover_tests(test_sdk TEST_PREFIX "sdk." DISCOVERY_TIMEOUT 60)

# A third party's workflow: install the SDK, build plugins/pointmass out of tree against it, drop it in via
# AACHER_PLUGIN_PATH, and have the unchanged host list it and pass check-plugin on it.
add_test(NAME sdk.out_of_tree_plugin
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/out_of_tree.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/out_of_tree $<$<TARGET_EXISTS:aacher>:$<TARGET_FILE:aacher>>)

# Every field and function pointer of the public C headers has a threading class plugin.h defines and a doc.
if(Python3_EXECUTABLE)
  add_test(NAME sdk.header_docs
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_header_docs.py ${PROJECT_SOURCE_DIR}/sdk/include/aacher)
endif()
