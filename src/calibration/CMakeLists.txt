# calibration: hard and soft iron from a recording (include/maghead/calibration.hpp). Uses core and geomag.
maghead_layer(calibration
  SOURCES
    calibration.cpp
    attitude_aided.cpp
    algebraic_fit.cpp
    geometric_fit.cpp
    checks.cpp
    robust.cpp
    covariance.cpp
    level.cpp
    horizontal.cpp
    consistency.cpp
  HEADERS
    calibration.hpp
    calibration_json.hpp
  USES core geomag
)
