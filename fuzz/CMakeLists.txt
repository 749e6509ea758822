# libFuzzer targets (clang only; configured with -DCADENCE_FUZZ=ON). fuzz/run.sh runs them.
# The library sources are compiled into the fuzzer itself so that they carry the coverage
# instrumentation and the sanitizers without changing the ordinary cadence_motion target.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CADENCE_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
set(fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_executable(fuzz_bvh
  fuzz_bvh.cpp
  ${PROJECT_SOURCE_DIR}/motion/skeleton.cpp
  ${PROJECT_SOURCE_DIR}/motion/rotation.cpp
  ${PROJECT_SOURCE_DIR}/motion/fk.cpp
  ${PROJECT_SOURCE_DIR}/motion/bvh.cpp
)
target_include_directories(fuzz_bvh PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(fuzz_bvh PRIVATE ${fuzz_flags})
target_link_options(fuzz_bvh PRIVATE ${fuzz_flags})
target_link_libraries(fuzz_bvh PRIVATE cadence::core Eigen3::Eigen cadence_warnings)

# The audio path: decoding from memory (libsndfile virtual I/O), then the whole analysis.
add_executable(fuzz_audio
  fuzz_audio.cpp
  ${PROJECT_SOURCE_DIR}/audio/audio_file.cpp
  ${PROJECT_SOURCE_DIR}/audio/stft.cpp
  ${PROJECT_SOURCE_DIR}/audio/onset.cpp
  ${PROJECT_SOURCE_DIR}/audio/tempo.cpp
  ${PROJECT_SOURCE_DIR}/audio/beats.cpp
  ${PROJECT_SOURCE_DIR}/audio/analyze.cpp
)
target_include_directories(fuzz_audio PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(fuzz_audio PRIVATE ${fuzz_flags})
target_link_options(fuzz_audio PRIVATE ${fuzz_flags})
target_link_libraries(fuzz_audio PRIVATE cadence::core Eigen3::Eigen PkgConfig::SNDFILE kissfft::kissfft-float
  cadence_warnings)
