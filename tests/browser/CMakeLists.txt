# The report's browser test: the bundled demo (`cadence dance` on examples/music and a copy of examples/db,
# with --report) and `cadence report --plan` on its output; headless Chromium opens each page in its
# #selftest mode (the page counts its music-beat markers, clicks play, waits, reads the playhead and
# writes what it saw into the DOM), and takes a screenshot. Skipped with a message when chromium is not
# installed (scripts/setup.sh test installs it).
find_program(CADENCE_CHROMIUM NAMES chromium chromium-browser google-chrome)
set(browser_test "browser: demo report opens without errors, shows every music beat, play moves the playhead")
add_test(NAME ${browser_test}
  COMMAND ${CMAKE_COMMAND}
    -DCADENCE=$<TARGET_FILE:cadence>
    -DCHROMIUM=${CADENCE_CHROMIUM}
    -DDATABASE=${PROJECT_SOURCE_DIR}/examples/db
    -DMUSIC=${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/demo
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_browser_test.cmake)
set_tests_properties(${browser_test} PROPERTIES TIMEOUT 240 SKIP_REGULAR_EXPRESSION "SKIPPED:" LABELS browser)

# `cadence report` from the command line, without a browser.
set(report_dir ${CMAKE_CURRENT_BINARY_DIR}/cli)
file(MAKE_DIRECTORY ${report_dir})
add_test(NAME "cli: report previews a clip without music"
  COMMAND cadence report --motion ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh -o ${report_dir}/walk.html
          --json ${report_dir}/walk.json)
set_tests_properties("cli: report previews a clip without music" PROPERTIES
  PASS_REGULAR_EXPRESSION "motion: 2\\.85 s, [0-9]+ motion beats.*foot skate:.*wrote .*walk.html and .*walk.json")
add_test(NAME "cli: report with music prints the alignment summary"
  COMMAND cadence report --motion ${PROJECT_SOURCE_DIR}/examples/db/05_06.bvh
          --music ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav -o ${report_dir}/dance.html)
set_tests_properties("cli: report with music prints the alignment summary" PROPERTIES
  PASS_REGULAR_EXPRESSION "music: [0-9]+ beats.*of music beats matched within ±70 ms, F-measure [0-9.]+.*beat alignment score \\(sigma 50 ms\\): over music beats [0-9.]+, over motion beats [0-9.]+")
add_test(NAME "cli: report refuses to overwrite its input"
  COMMAND cadence report --motion ${report_dir}/walk.html -o ${report_dir}/walk.html)
set_tests_properties("cli: report refuses to overwrite its input" PROPERTIES
  DEPENDS "cli: report previews a clip without music"
  PASS_REGULAR_EXPRESSION "error: .*walk.html: refusing to overwrite the input file")
add_test(NAME "cli: report names a malformed BVH"
  COMMAND cadence report --motion ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt -o ${report_dir}/bad.html)
set_tests_properties("cli: report names a malformed BVH" PROPERTIES
  PASS_REGULAR_EXPRESSION "error: .*CMakeLists.txt:1: ")
