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
  core/guards_test.cpp
  core/cli_scenario_test.cpp
)

maghead_add_test(geomag_tests
  geomag/official_values_test.cpp
  geomag/engine_test.cpp
  geomag/readers_test.cpp
  geomag/cli_field_test.cpp
  geomag/robust_input_test.cpp
)

maghead_add_test(pipeline_tests pipeline/fixed_format_test.cpp
  pipeline/axes_test.cpp
  pipeline/fast_trig_test.cpp
  pipeline/pipeline_test.cpp
  pipeline/cli_heading_test.cpp
  pipeline/robust_input_test.cpp
)
target_include_directories(pipeline_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline)
# Real-data validation on BROAD (prints docs/heading.md's figures; skips without ../shared).
add_executable(validate_broad ${PROJECT_SOURCE_DIR}/tools/validate_broad/validate_broad.cpp)
target_link_libraries(validate_broad PRIVATE maghead fmt::fmt-header-only maghead_build_flags)
target_compile_definitions(validate_broad PRIVATE MAGHEAD_SHARED_DIR="${MAGHEAD_SHARED_DIR}")
add_test(NAME pipeline.validate_broad COMMAND validate_broad --check)
set_tests_properties(pipeline.validate_broad PROPERTIES SKIP_RETURN_CODE 77)

maghead_add_test(calibration_tests calibration/calibration_test.cpp calibration/cli_calibrate_test.cpp
  calibration/uncertainty_test.cpp)

maghead_add_test(budget_tests budget/breakdown_test.cpp budget/sensitivity_test.cpp budget/monte_carlo_test.cpp budget/sweep_test.cpp budget/cli_budget_test.cpp)

# The I/O guarantees of every command (tests/cli): runs the real binary for stdout redirections.
maghead_add_test(cli_tests cli/cli_io_test.cpp cli/cli_newcomer_test.cpp)
target_include_directories(cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/cli ${CMAKE_CURRENT_SOURCE_DIR}/pipeline)
target_compile_definitions(cli_tests PRIVATE MAGHEAD_BINARY="$<TARGET_FILE:maghead_app>"
                                             MAGHEAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(cli_tests maghead_app)

# The layering holds at compile time: a core source cannot include a geomag header (docs/architecture.md).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/wrong_way_include.cpp "#include \"maghead/geomag.hpp\"\nint main() { return 0; }\n")
add_test(NAME layers.core_cannot_include_geomag
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${PROJECT_BINARY_DIR}/layers/core/include
                 ${CMAKE_CURRENT_BINARY_DIR}/wrong_way_include.cpp)
set_tests_properties(layers.core_cannot_include_geomag PROPERTIES WILL_FAIL TRUE)
# ... while the same include from the geomag layer compiles (the test above fails for the right reason).
add_test(NAME layers.geomag_includes_geomag
         COMMAND ${CMAKE_CXX_COMPILER} -std=c++20 -fsyntax-only -I${PROJECT_BINARY_DIR}/layers/core/include
                 -I${PROJECT_BINARY_DIR}/layers/geomag/include ${CMAKE_CURRENT_BINARY_DIR}/wrong_way_include.cpp)

# The AHRS on the 11 shared BROAD trials: real-time, smoothed and compass figures (docs/ahrs.md); skips without them.
add_executable(validate_ahrs ${PROJECT_SOURCE_DIR}/tools/validate_broad/validate_ahrs.cpp)
if(NOT TARGET maghead_vqf_peer)
  add_subdirectory(${PROJECT_SOURCE_DIR}/bench/peer ${PROJECT_BINARY_DIR}/bench/peer)
endif()
target_link_libraries(validate_ahrs PRIVATE maghead maghead_vqf_peer fmt::fmt-header-only maghead_build_flags)
target_compile_definitions(validate_ahrs PRIVATE MAGHEAD_SHARED_DIR="${MAGHEAD_SHARED_DIR}")
add_test(NAME ahrs.validate_broad COMMAND validate_ahrs --check)
set_tests_properties(ahrs.validate_broad PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The VQF peer (bench/peer) against VQF 2.1.1's own BROAD figures (issue 11): a faithful peer or a failure.
add_test(NAME ahrs.vqf_peer_broad COMMAND validate_ahrs --vqf-check)
set_tests_properties(ahrs.vqf_peer_broad PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

maghead_add_test(ahrs_tests ahrs/orientation_error_test.cpp ahrs/ahrs_test.cpp ahrs/ahrs_mag_test.cpp ahrs/ahrs_stream_test.cpp ahrs/cli_ahrs_test.cpp
                 ahrs/cli_ahrs_refs_test.cpp ahrs/cli_ahrs_unit_test.cpp ahrs/simulate_test.cpp)
target_compile_definitions(ahrs_tests PRIVATE MAGHEAD_BINARY="$<TARGET_FILE:maghead_app>")
add_dependencies(ahrs_tests maghead_app)

# Fault injection: the LD_PRELOAD shim that fails reads and writes at chosen byte offsets, and the tests using it.
add_subdirectory(fault)
