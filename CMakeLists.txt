cmake_minimum_required(VERSION 3.25)
project(cadence VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Music-to-motion synchronization: motion beats, music beats, dance synthesis")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CADENCE_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(CADENCE_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(CADENCE_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(CADENCE_BUILD_TESTS "Build the test executables" ${PROJECT_IS_TOP_LEVEL})
option(CADENCE_BUILD_BENCH "Build the benchmark programs (bench/)" ${PROJECT_IS_TOP_LEVEL})
option(CADENCE_HEADER_CHECK "With the tests: compile each public header on its own (cadence_header_check)"
       ON)

include(GNUInstallDirs)
include(cmake/CadencePublicHeaders.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
find_package(kissfft CONFIG REQUIRED COMPONENTS SHARED float)  # Debian ships only the shared float build
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

# Warnings for every target of ours, through one interface target.
add_library(cadence_warnings INTERFACE)
target_compile_options(cadence_warnings INTERFACE -Wall -Wextra -Wpedantic
                       $<$<BOOL:${CADENCE_WERROR}>:-Werror>)
if(CADENCE_SANITIZE)
  target_compile_options(cadence_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=all)
  target_link_options(cadence_warnings INTERFACE -fsanitize=address,undefined)
endif()
install(TARGETS cadence_warnings EXPORT cadenceTargets)

add_subdirectory(src/core)
add_subdirectory(motion)
add_subdirectory(audio)
add_subdirectory(sync)
add_subdirectory(src/cli)
if(CADENCE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(CADENCE_FUZZ)
  add_subdirectory(fuzz)
endif()

if(CADENCE_BUILD_TESTS)
  if(CADENCE_HEADER_CHECK)
    cadence_check_public_headers()  # target cadence_header_check: each public header compiles on its own
  endif()
  enable_testing()
  add_subdirectory(tests)
endif()

# Install and export: find_package(cadence) gives cadence::core, cadence::motion, cadence::audio,
# cadence::eval, cadence::synth, cadence::preview, cadence::sync_io and cadence::sync (all four).
include(CMakePackageConfigHelpers)
install(EXPORT cadenceTargets NAMESPACE cadence:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cadence)
configure_package_config_file(cmake/cadenceConfig.cmake.in
  ${PROJECT_BINARY_DIR}/cadenceConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cadence)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cadenceConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cadenceConfig.cmake ${PROJECT_BINARY_DIR}/cadenceConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cadence)
