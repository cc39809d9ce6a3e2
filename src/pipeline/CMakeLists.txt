# The per-sample heading pipeline (axis mapping, calibration, levelling, tilt compensation, declination, flags).
target_sources(maghead PRIVATE
  axes.cpp
  pipeline.cpp
)
