# aacher_test_support: what the tests share to drive plugins as the host does (README.md, Support). It uses only
# the SDK's headers, the standard library and GoogleTest.
add_library(aacher_test_support STATIC plugin_support.cpp)
target_include_directories(aacher_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(aacher_test_support PUBLIC aacher_sdk GTest::gtest PRIVATE ${CMAKE_DL_LIBS})
