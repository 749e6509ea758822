# A separate project that uses Cadence through its installed CMake package (find_package(cadence)):
# proves the export works. Built by the `install.consumer` CTest entry against a temporary install.
cmake_minimum_required(VERSION 3.25)
project(cadence_consumer LANGUAGES CXX)
find_package(cadence 0.1 REQUIRED CONFIG)
add_executable(clip_tempo clip_tempo.cpp)
target_link_libraries(clip_tempo PRIVATE cadence::motion cadence::audio cadence::eval)
target_compile_features(clip_tempo PRIVATE cxx_std_20)
