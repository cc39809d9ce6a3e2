# Geomagnetic models (issue 3): engine, model, readers, built-in tables, scenario integration.
target_sources(maghead PRIVATE
  engine.cpp
  model.cpp
  elements.cpp
  readers.cpp
  builtin.cpp
  geomag.cpp
  scenario_model_field.cpp
  tables/wmm2025.cpp
  tables/wmmhr2025.cpp
  tables/igrf14.cpp
)

# The generator of tables/*.cpp (not built by default): see data/README.md.
add_executable(geomag_tables EXCLUDE_FROM_ALL ${PROJECT_SOURCE_DIR}/tools/geomag_tables/main.cpp)
target_link_libraries(geomag_tables PRIVATE maghead fmt::fmt-header-only maghead_build_flags)
