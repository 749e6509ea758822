# tests_audio: decoding, STFT, onsets, tempo, beats, analyze_music; the corpus test needs ../shared.
add_executable(tests_audio
  test_audio_file.cpp
  test_stft.cpp
  test_onset.cpp
  test_tempo.cpp
  test_beats.cpp
  test_analyze.cpp
)
# libsndfile directly too: the decoding tests write FLAC / Ogg fixtures that cadence::audio only reads.
target_link_libraries(tests_audio PRIVATE cadence::audio cadence_catch_main PkgConfig::SNDFILE cadence_warnings)
catch_discover_tests(tests_audio TEST_PREFIX "audio: " PROPERTIES LABELS audio)
