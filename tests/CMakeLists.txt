find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB_RECURSE DLOPLAN_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(dloplan_tests ${DLOPLAN_TEST_SOURCES} support/numdiff.cpp)
target_include_directories(dloplan_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dloplan_tests PRIVATE dloplan nlohmann_json::nlohmann_json fmt::fmt
  GTest::gtest GTest::gtest_main dloplan_warnings)
target_compile_definitions(dloplan_tests PRIVATE
  DLOPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DLOPLAN_CLI="$<TARGET_FILE:dloplan_cli>")
add_dependencies(dloplan_tests dloplan_cli)
gtest_discover_tests(dloplan_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
