# geomag: geomagnetic models (issue 3): engine, model, readers, built-in tables, the one model lookup, and the
# scenario file (whose earth_field may name a model). Uses core.
maghead_layer(geomag
  SOURCES
    engine.cpp
    model.cpp
    elements.cpp
    readers.cpp
    builtin.cpp
    geomag.cpp
    lookup.cpp
    scenario_io.cpp
    tables/wmm2025.cpp
    tables/wmmhr2025.cpp
    tables/igrf14.cpp
  HEADERS
    geomag.hpp
    geomag/engine.hpp
    geomag/model.hpp
    geomag/elements.hpp
    geomag/readers.hpp
    scenario_io.hpp
  USES core
)

# The generator of tables/*.cpp (not built by default): see data/README.md.
add_executable(geomag_tables EXCLUDE_FROM_ALL ${PROJECT_SOURCE_DIR}/tools/geomag_tables/main.cpp)
target_link_libraries(geomag_tables PRIVATE maghead_geomag fmt::fmt-header-only maghead_build_flags)
