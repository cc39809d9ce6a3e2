# Magnetometer calibration (include/maghead/calibration.hpp).
target_sources(maghead PRIVATE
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
)
