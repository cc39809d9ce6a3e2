# The AHRS (issue 11): error-state Kalman filter, two-filter smoother, BROAD's orientation error metric.
target_sources(maghead PRIVATE
  ahrs.cpp
  smoother.cpp
  orientation_error.cpp
)
