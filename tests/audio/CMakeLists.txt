# tests_audio: decoding, STFT, onsets, tempo, beats, analyze_music; the corpus test needs ../shared.
add_executable(tests_audio
  test_audio_file.cpp
  test_stft.cpp
  test_onset.cpp
  test_tempo.cpp
  test_beats.cpp
  test_meter.cpp
  test_rhythm_pattern.cpp
  test_analyze.cpp
  test_structure.cpp
)
# libsndfile directly too: the decoding tests write FLAC / Ogg fixtures that cadence::audio only reads.
target_link_libraries(tests_audio PRIVATE cadence::audio cadence_catch_main PkgConfig::SNDFILE cadence_warnings)
catch_discover_tests(tests_audio TEST_PREFIX "audio: " PROPERTIES LABELS audio)

# The `cadence analyze` binary on the bundled example music and on a bad file (exit code 1, message
# naming the file).
set(cadence_example_music ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav)
add_test(NAME "cli: analyze prints tempo and beats" COMMAND cadence analyze ${cadence_example_music})
set_tests_properties("cli: analyze prints tempo and beats" PROPERTIES LABELS audio
  PASS_REGULAR_EXPRESSION "dev_hiphop_90.wav: tempo (89\\.[5-9]|90\\.[0-4])[0-9]* BPM, [0-9]+ beats")
add_test(NAME "cli: analyze --json - prints the analysis" COMMAND cadence analyze ${cadence_example_music} --json - --envelope)
set_tests_properties("cli: analyze --json - prints the analysis" PROPERTIES LABELS audio
  PASS_REGULAR_EXPRESSION "\"beat_times_s\": \\[[ \n]*[0-9].*\"envelope\": {.*\"frames_per_s\": (99|100)\\.")
add_test(NAME "cli: analyze rejects a file that is not audio" COMMAND cadence analyze ${CMAKE_CURRENT_SOURCE_DIR}/data/not_audio.wav)
set_tests_properties("cli: analyze rejects a file that is not audio" PROPERTIES LABELS audio
  PASS_REGULAR_EXPRESSION "error: .*not_audio.wav: cannot open")
add_test(NAME "cli: analyze rejects an out-of-range tempo hint" COMMAND cadence analyze ${cadence_example_music} --tempo-hint 999)
set_tests_properties("cli: analyze rejects an out-of-range tempo hint" PROPERTIES LABELS audio
  PASS_REGULAR_EXPRESSION "error: tempo: tempo_hint_bpm=999")
