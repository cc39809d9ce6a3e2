# The CLI layer (above every library layer): every subcommand is a library function that the tests call
# in-process. It includes only public headers (maghead/...) and its own.
add_library(maghead_cli STATIC
  cli.cpp
  output.cpp
  columns.cpp
  io.cpp
  csv_writer.cpp
  log_input.cpp
  hints.cpp
  cmd_scenario.cpp
  field_elements.cpp
  cmd_field.cpp
  cmd_grid.cpp
  cmd_heading.cpp
  heading_options.cpp
  cmd_budget.cpp
  cmd_calibrate.cpp
  cmd_ahrs.cpp
  ahrs_input.cpp
  cmd_simulate.cpp
  vector_option.cpp
)
target_include_directories(maghead_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maghead_cli PUBLIC maghead::maghead CLI11::CLI11 fmt::fmt-header-only PRIVATE maghead_build_flags)
add_dependencies(maghead_cli maghead_layer_check)
target_compile_definitions(maghead_cli PRIVATE MAGHEAD_VERSION="${PROJECT_VERSION}")
