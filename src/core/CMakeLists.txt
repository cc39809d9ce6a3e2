# core: conventions, axis mappings, attitude, field, sensor model, heading, scenario chain, calibration file, JSON and
# CSV input.
# Uses no other layer.
maghead_layer(core
  SOURCES
    conventions.cpp
    axes.cpp
    attitude.cpp
    field.cpp
    sensor_model.cpp
    heading.cpp
    calibration_io.cpp
    json_input.cpp
    csv.cpp
    column_names.cpp
    scenario.cpp
    deviation.cpp
    option_style.cpp
  HEADERS
    types.hpp
    error.hpp
    conventions.hpp
    axes.hpp
    attitude.hpp
    field.hpp
    sensor_model.hpp
    heading.hpp
    calibration_io.hpp
    json_input.hpp
    csv.hpp
    column_names.hpp
    scenario.hpp
    deviation.hpp
    option_style.hpp
)
target_link_libraries(maghead_core PUBLIC nlohmann_json::nlohmann_json)
