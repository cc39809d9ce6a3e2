# The maghead library. Each area lists its own sources; no globbing.
add_library(maghead
  core/conventions.cpp
  core/attitude.cpp
  core/field.cpp
  core/sensor_model.cpp
  core/heading.cpp
  core/calibration_io.cpp
  core/json_input.cpp
  core/csv.cpp
  core/scenario.cpp
  core/deviation.cpp
)
add_library(maghead::maghead ALIAS maghead)
target_compile_features(maghead PUBLIC cxx_std_20)
target_include_directories(maghead PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(maghead
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE $<BUILD_INTERFACE:maghead_build_flags> $<BUILD_INTERFACE:fmt::fmt-header-only> $<BUILD_INTERFACE:FastFloat::fast_float> Threads::Threads)
set_target_properties(maghead PROPERTIES POSITION_INDEPENDENT_CODE ON)

# Areas (each adds its sources to the maghead target):
add_subdirectory(geomag)
add_subdirectory(pipeline)
add_subdirectory(budget)
add_subdirectory(calibration)
