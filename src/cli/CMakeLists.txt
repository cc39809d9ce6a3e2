# The CLI library: every subcommand is a library function that the tests call in-process.
add_library(maghead_cli STATIC
  cli.cpp
  output.cpp
  columns.cpp
  cmd_scenario.cpp
  cmd_field.cpp
  cmd_heading.cpp
  cmd_budget.cpp
  cmd_calibrate.cpp
  cmd_ahrs.cpp
)
target_include_directories(maghead_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maghead_cli PUBLIC maghead::maghead CLI11::CLI11 fmt::fmt-header-only PRIVATE maghead_build_flags)
target_compile_definitions(maghead_cli PRIVATE MAGHEAD_VERSION="${PROJECT_VERSION}")
