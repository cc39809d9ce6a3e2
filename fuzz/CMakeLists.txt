# libFuzzer targets (clang only): configure a separate build with
#   CC=clang CXX=clang++ cmake -S . -B build-fuzz -DMAGHEAD_BUILD_FUZZERS=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
# `make fuzz` runs each target for FUZZ_SECONDS; CI runs each for a short bounded time.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MAGHEAD_BUILD_FUZZERS needs clang (libFuzzer)")
endif()

function(maghead_add_fuzzer name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE maghead::maghead maghead_cli)
endfunction()

maghead_add_fuzzer(fuzz_scenario_json fuzz_scenario_json.cpp)
maghead_add_fuzzer(fuzz_calibration_json fuzz_calibration_json.cpp)
maghead_add_fuzzer(fuzz_csv fuzz_csv.cpp)
maghead_add_fuzzer(fuzz_coefficients fuzz_coefficients.cpp)
maghead_add_fuzzer(fuzz_cli_args fuzz_cli_args.cpp)
maghead_add_fuzzer(fuzz_logs fuzz_logs.cpp)
