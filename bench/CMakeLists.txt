# Google Benchmark programs (-DMAGHEAD_BUILD_BENCHMARKS=ON). Each compares maghead with a peer in the same run.

# Pipeline: `maghead heading` on a 10-million-row CSV vs an awk script; the per-sample computation alone.
add_executable(bench_pipeline bench_pipeline.cpp)
target_link_libraries(bench_pipeline PRIVATE maghead maghead_cli benchmark::benchmark fmt::fmt-header-only maghead_build_flags)
target_compile_definitions(bench_pipeline PRIVATE MAGHEAD_BENCH_AWK_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/heading_peer.awk")

# Calibration: the ellipsoid fit at several N (complexity); one-pass scatter vs a dense N x 10 design (peer).
add_executable(bench_calibration bench_calibration.cpp)
target_include_directories(bench_calibration PRIVATE ${PROJECT_SOURCE_DIR}/src/calibration)
target_link_libraries(bench_calibration PRIVATE maghead benchmark::benchmark maghead_build_flags)

# Budget: 1 million Monte Carlo trials of Example 6.1 (issue 6) vs a plain run_scenario loop.
add_executable(bench_budget bench_budget.cpp)
target_link_libraries(bench_budget PRIVATE maghead benchmark::benchmark maghead_build_flags)

# Geomagnetic models (issue 3): maghead vs GeographicLib 2.1.2 MagneticModel / MagneticCircle, same coefficients.
find_library(MAGHEAD_GEOGRAPHICLIB_LIBRARY GeographicLib REQUIRED)
add_executable(bench_geomag bench_geomag.cpp geographiclib_model.cpp)
target_link_libraries(bench_geomag PRIVATE maghead benchmark::benchmark fmt::fmt-header-only ${MAGHEAD_GEOGRAPHICLIB_LIBRARY} maghead_build_flags)

# Grid (issue 15 item 5): the CLI's streaming tiles vs its previous 64-row blocks, same grid, same run.
add_executable(bench_grid bench_grid.cpp)
target_link_libraries(bench_grid PRIVATE maghead maghead_cli benchmark::benchmark fmt::fmt-header-only maghead_build_flags)

# The VQF peer library and the plain C++ whole-tool peer vqf_csv (bench/peer; also used by validate_ahrs).
if(NOT TARGET maghead_vqf_peer)
  add_subdirectory(peer)
endif()

# AHRS (issue 11): full update, batch and smoother per sample vs the VQF peer and a Mahony complementary filter
# (peers, same run). The whole tool: bench/ahrs_tool.sh BUILD_DIR times `maghead ahrs` against vqf_csv.
add_executable(bench_ahrs bench_ahrs.cpp)
target_link_libraries(bench_ahrs PRIVATE maghead maghead_vqf_peer benchmark::benchmark maghead_build_flags)
