# libFuzzer targets (clang only; configured with -DCADENCE_FUZZ=ON). fuzz/run.sh runs them.
# The library sources are compiled into the fuzzer itself so that they carry the coverage
# instrumentation and the sanitizers without changing the ordinary library targets.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CADENCE_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
function(cadence_add_fuzzer name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE ${fuzz_flags})
  target_link_options(${name} PRIVATE ${fuzz_flags})
endfunction()

cadence_add_fuzzer(fuzz_bvh
  fuzz_bvh.cpp
  ${PROJECT_SOURCE_DIR}/motion/skeleton.cpp
  ${PROJECT_SOURCE_DIR}/motion/rotation.cpp
  ${PROJECT_SOURCE_DIR}/motion/fk.cpp
  ${PROJECT_SOURCE_DIR}/motion/bvh.cpp
)
target_link_libraries(fuzz_bvh PRIVATE cadence::core Eigen3::Eigen cadence_warnings)

# The audio path: decoding from memory (libsndfile virtual I/O), then the whole analysis.
cadence_add_fuzzer(fuzz_audio
  fuzz_audio.cpp
  ${PROJECT_SOURCE_DIR}/audio/audio_file.cpp
  ${PROJECT_SOURCE_DIR}/audio/stft.cpp
  ${PROJECT_SOURCE_DIR}/audio/onset.cpp
  ${PROJECT_SOURCE_DIR}/audio/tempo.cpp
  ${PROJECT_SOURCE_DIR}/audio/beats.cpp
  ${PROJECT_SOURCE_DIR}/audio/rhythm_pattern.cpp
  ${PROJECT_SOURCE_DIR}/audio/analyze.cpp
  ${PROJECT_SOURCE_DIR}/audio/structure.cpp
)
target_link_libraries(fuzz_audio PRIVATE cadence::core Eigen3::Eigen PkgConfig::SNDFILE kissfft::kissfft-float
  cadence_warnings)
