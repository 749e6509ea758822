# cadence_audio: decoding (libsndfile), STFT (KissFFT), onset envelope, tempo, beats.
add_library(cadence_audio
  audio_file.cpp
  stft.cpp
  onset.cpp
  tempo.cpp
  beats.cpp
  rhythm_pattern.cpp
  analyze.cpp
  structure.cpp
)
add_library(cadence::audio ALIAS cadence_audio)
target_include_directories(cadence_audio PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cadence>)
target_compile_features(cadence_audio PUBLIC cxx_std_20)
target_link_libraries(cadence_audio
  PUBLIC cadence::core Eigen3::Eigen
  PRIVATE PkgConfig::SNDFILE kissfft::kissfft-float cadence_warnings)
set_target_properties(cadence_audio PROPERTIES EXPORT_NAME audio POSITION_INDEPENDENT_CODE ON)
install(TARGETS cadence_audio EXPORT cadenceTargets)
cadence_public_headers(cadence_audio audio audio_file.h stft.h onset.h tempo.h beats.h rhythm_pattern.h analyze.h structure.h)
