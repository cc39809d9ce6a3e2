# ahrs: the gyro-aided attitude and heading estimator (issue 11): error-state Kalman filter, two-filter smoother,
# BROAD's orientation error metric. Uses core (sensor model, conventions) and pipeline (sensor axes).
maghead_layer(ahrs
  SOURCES
    ahrs.cpp
    ahrs_mag.cpp
    ahrs_setup.cpp
    smoother.cpp
    orientation_error.cpp
    sensor_check.cpp
    simulate.cpp
  HEADERS
    ahrs.hpp
    orientation_error.hpp
    sensor_check.hpp
    simulate.hpp
  USES core pipeline
)
# The pipeline layer's internal fast atan2 (src/pipeline/fast_trig.hpp, header-only, 1e-11 rad): the AHRS output
# needs three angles per sample, a third of its time with libm's atan2.
target_include_directories(maghead_ahrs PRIVATE ${PROJECT_SOURCE_DIR}/src/pipeline)
