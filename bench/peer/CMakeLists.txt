# The VQF peer (vqf_peer.hpp): a re-implementation of VQF (Laidig & Seel 2023) for benchmarks and validation
# only, never installed. Added from bench/ and tests/ (validate_ahrs), whichever comes first.
add_library(maghead_vqf_peer STATIC vqf_peer.cpp)
target_include_directories(maghead_vqf_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(maghead_vqf_peer PUBLIC cxx_std_20)
target_link_libraries(maghead_vqf_peer PRIVATE maghead_build_flags)

# The plain C++ whole-tool peer: reads the CSV with fgets + strtod, runs the VQF peer, prints t and quaternion.
add_executable(vqf_csv vqf_csv.cpp)
target_link_libraries(vqf_csv PRIVATE maghead_vqf_peer maghead_build_flags)
