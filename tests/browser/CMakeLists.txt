# The report's browser test: headless Chromium opens a generated report in its #selftest mode (the page
# clicks play, waits, and writes what it saw into the DOM), and a screenshot is taken. Skipped with a
# message when chromium is not installed (scripts/setup.sh test installs it).
find_program(CADENCE_CHROMIUM NAMES chromium chromium-browser google-chrome)
set(report_music ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav)
set(report_motion ${PROJECT_SOURCE_DIR}/examples/db/05_06.bvh)
add_test(NAME "browser: report opens without errors, shows every music beat, play moves the playhead"
  COMMAND ${CMAKE_COMMAND}
    -DCADENCE=$<TARGET_FILE:cadence>
    -DCHROMIUM=${CADENCE_CHROMIUM}
    -DMOTION=${report_motion}
    -DMUSIC=${report_music}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/report
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_browser_test.cmake)
set_tests_properties("browser: report opens without errors, shows every music beat, play moves the playhead"
  PROPERTIES TIMEOUT 180 SKIP_REGULAR_EXPRESSION "SKIPPED:" LABELS browser)
