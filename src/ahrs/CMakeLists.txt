# ahrs: the gyro-aided attitude and heading estimator (issue 11): error-state Kalman filter, two-filter smoother,
# BROAD's orientation error metric. Uses core (sensor model, conventions) and pipeline (sensor axes).
maghead_layer(ahrs
  SOURCES
    ahrs.cpp
    smoother.cpp
    orientation_error.cpp
  HEADERS
    ahrs.hpp
    orientation_error.hpp
  USES core pipeline
)
