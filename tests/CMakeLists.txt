include(GoogleTest)

# Where test data lives: the project's own copies (tests/data) and the optional ../shared beside the checkout.
set(MAGHEAD_TEST_DATA_DIR ${CMAKE_CURRENT_SOURCE_DIR}/data)
get_filename_component(MAGHEAD_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)

add_library(maghead_test_support INTERFACE)
target_include_directories(maghead_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_compile_definitions(maghead_test_support INTERFACE
  MAGHEAD_TEST_DATA_DIR="${MAGHEAD_TEST_DATA_DIR}" MAGHEAD_SHARED_DIR="${MAGHEAD_SHARED_DIR}")
target_link_libraries(maghead_test_support INTERFACE maghead::maghead maghead_cli GTest::gtest GTest::gtest_main)

# maghead_add_test(name sources...): one GoogleTest executable, its tests discovered by CTest.
function(maghead_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE maghead_test_support maghead_build_flags)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

maghead_add_test(core_tests
  core/conventions_test.cpp
  core/attitude_test.cpp
  core/field_test.cpp
  core/heading_test.cpp
  core/example_6_1_test.cpp
  core/json_input_test.cpp
  core/calibration_io_test.cpp
  core/csv_test.cpp
  core/cli_scenario_test.cpp
)
