cmake_minimum_required(VERSION 3.20)
project(maghead VERSION 0.1.0 DESCRIPTION "Magnetometer to true heading, with calibration, geomagnetic models and error budgets" LANGUAGES CXX)

option(MAGHEAD_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(MAGHEAD_BUILD_APPS "Build the maghead command-line tool" ${PROJECT_IS_TOP_LEVEL})
option(MAGHEAD_BUILD_BENCHMARKS "Build the Google Benchmark programs (needs libbenchmark-dev, libgeographiclib-dev)" OFF)
option(MAGHEAD_BUILD_FUZZERS "Build the libFuzzer targets in fuzz/ (clang only)" OFF)
option(MAGHEAD_BUILD_PYTHON "Build the Python package (needs Python 3 development files and pybind11; skipped when missing)" ${PROJECT_IS_TOP_LEVEL})
option(MAGHEAD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt 9 REQUIRED)
find_package(FastFloat REQUIRED)
find_package(Threads REQUIRED)

# Private build settings: warnings and sanitizers never leak into consumers.
add_library(maghead_build_flags INTERFACE)
target_compile_options(maghead_build_flags INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)  # GCC 12 false positive in std::string (PR 105329)
if(MAGHEAD_SANITIZE OR MAGHEAD_BUILD_FUZZERS)
  target_compile_options(maghead_build_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(maghead_build_flags INTERFACE -fsanitize=address,undefined)
endif()
if(MAGHEAD_BUILD_FUZZERS)
  # Coverage instrumentation for the whole library, so libFuzzer sees into the parsers. The tests may be built in
  # the same tree (CI does: one instrumented build serves the sanitizer lane and the fuzzers).
  target_compile_options(maghead_build_flags INTERFACE -fsanitize=fuzzer-no-link)
endif()

add_subdirectory(src)  # the layer libraries and the maghead umbrella (docs/architecture.md)

if(MAGHEAD_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  add_subdirectory(src/cli)
  add_subdirectory(apps/maghead)
endif()

if(MAGHEAD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# The Python package: built when Python and pybind11 are found (python/CMakeLists.txt returns early otherwise).
# Not with the sanitizers: the extension would need the sanitizer runtime preloaded into the interpreter.
if(MAGHEAD_BUILD_PYTHON AND NOT MAGHEAD_SANITIZE AND NOT MAGHEAD_BUILD_FUZZERS)
  add_subdirectory(python)
endif()

if(MAGHEAD_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

if(MAGHEAD_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# ---- install and export: find_package(maghead) gives maghead::maghead ----
install(DIRECTORY include/maghead DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS maghead ${MAGHEAD_LAYER_TARGETS} EXPORT magheadTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT magheadTargets NAMESPACE maghead:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maghead)
configure_package_config_file(cmake/magheadConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/magheadConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maghead)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/magheadConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/magheadConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/magheadConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maghead)
