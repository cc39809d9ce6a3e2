# pipeline: the per-sample heading pipeline (axis mapping with core's axes.hpp, calibration, levelling, tilt
# compensation, declination, flags) and the reference policy. Uses core, geomag and calibration.
maghead_layer(pipeline
  SOURCES
    pipeline.cpp
    geometry.cpp
    heading_stats.cpp
    reference_policy.cpp
    plausibility.cpp
  HEADERS
    pipeline.hpp
    heading_stats.hpp
    reference_policy.hpp
    plausibility.hpp
  USES core geomag calibration
)
# The block kernels (geometry.cpp, and the checks in pipeline.cpp) are written with selects instead of branches so
# that GCC vectorises them; two flags let it: -fno-math-errno (the square roots never see a negative argument, and nothing reads errno) and
# -fno-trapping-math (both sides of a select may be evaluated; nothing reads the floating-point exception flags).
# Neither changes a result: no reassociation, no contraction, IEEE rounding as before.
set_source_files_properties(pipeline.cpp geometry.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
