# A project that uses an installed maghead through find_package. CI builds it against a temporary install prefix:
#   cmake -S examples/consumer -B build-consumer -DCMAKE_PREFIX_PATH=<prefix> && cmake --build build-consumer
cmake_minimum_required(VERSION 3.20)
project(maghead_consumer LANGUAGES CXX)
find_package(maghead 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE maghead::maghead)
