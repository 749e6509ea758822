# cmake -DCADENCE=... -DCHROMIUM=... -DDATABASE=... -DMUSIC=... -DWORK_DIR=... -P run_browser_test.cmake
#
# 1. the bundled demo: `cadence dance MUSIC --db WORK_DIR/db -o dance.bvh --report demo.html` (on a copy
#    of the database, so the index is not written into the source tree), then `cadence report` on its
#    output with --plan and --json (report.html, metrics.json);
# 2. for each page, headless Chromium loads PAGE#selftest and dumps the DOM after the page's self-test
#    ran (it counts the music-beat markers, clicks Play, waits 1.5 s, reads the playhead, collects errors);
# 3. checks: no page errors (window.onerror, console.error, unhandled rejections) and no "Uncaught" in
#    Chromium's console log, as many markers as the music has beats (the plan JSON's count), the
#    playhead moved; then a screenshot, WORK_DIR/<page>.png.
include("${CMAKE_CURRENT_LIST_DIR}/../run_steps.cmake")
skip_unless_installed(CHROMIUM chromium "the browser test needs it")
copy_database("${DATABASE}" "${WORK_DIR}")

run_step(out "${CADENCE}" dance "${MUSIC}" --db "${WORK_DIR}/db" -o "${WORK_DIR}/dance.bvh" --report "${WORK_DIR}/demo.html")
message(STATUS "${out}")
run_step(out "${CADENCE}" report --motion "${WORK_DIR}/dance.bvh" --music "${MUSIC}" --plan "${WORK_DIR}/dance.plan.json"
    -o "${WORK_DIR}/report.html" --json "${WORK_DIR}/metrics.json")
message(STATUS "${out}")
file(READ "${WORK_DIR}/dance.plan.json" plan)
string(JSON music_beats GET "${plan}" music beat_count)

# A fresh profile and no background services: nothing reaches the network.
set(chromium_args --headless --no-sandbox --disable-gpu --disable-background-networking
    --disable-component-update --disable-sync --no-first-run --disable-default-apps
    --disable-extensions --autoplay-policy=no-user-gesture-required
    --user-data-dir=${WORK_DIR}/profile --enable-logging=stderr --v=0)
function(check_page page)
  execute_process(
    COMMAND "${CHROMIUM}" ${chromium_args} --virtual-time-budget=10000 --dump-dom
            "file://${WORK_DIR}/${page}.html#selftest"
    RESULT_VARIABLE rc OUTPUT_VARIABLE dom ERROR_VARIABLE log TIMEOUT 120)
  file(WRITE "${WORK_DIR}/${page}.chromium.log" "${log}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "chromium --dump-dom failed (${rc}); log in ${WORK_DIR}/${page}.chromium.log")
  endif()
  string(REGEX MATCH "CADENCE_SELFTEST ({[^<]*}) END_SELFTEST" found "${dom}")
  if(NOT found)
    message(FATAL_ERROR "the page's self-test wrote no result (did the script fail?); log in ${WORK_DIR}/${page}.chromium.log")
  endif()
  set(result "${CMAKE_MATCH_1}")
  message(STATUS "self-test of ${page}: ${result}")

  string(JSON error_count LENGTH "${result}" errors)
  if(NOT error_count EQUAL 0)
    string(JSON errors GET "${result}" errors)
    message(FATAL_ERROR "page errors: ${errors}")
  endif()
  if(log MATCHES "Uncaught")
    message(FATAL_ERROR "uncaught exception in Chromium's console log: see ${WORK_DIR}/${page}.chromium.log")
  endif()
  string(JSON markers GET "${result}" music_beat_markers)
  if(NOT music_beats GREATER 0 OR NOT markers EQUAL music_beats)
    message(FATAL_ERROR "the page shows ${markers} music-beat markers, the music has ${music_beats} beats")
  endif()
  string(JSON moved GET "${result}" playhead_moved)
  string(JSON time0 GET "${result}" time0)
  string(JSON time1 GET "${result}" time1)
  if(NOT moved)
    message(FATAL_ERROR "pressing play did not move the playhead (time ${time0} -> ${time1} s)")
  endif()
  string(JSON span0 GET "${result}" span0_s)
  string(JSON span1 GET "${result}" span1_s)
  string(JSON zoomed_markers GET "${result}" music_beat_markers_zoomed)
  if(NOT span1 LESS span0)
    message(FATAL_ERROR "zooming in did not narrow the time axis (${span0} -> ${span1} s)")
  endif()
  if(NOT zoomed_markers EQUAL music_beats)
    message(FATAL_ERROR "after zooming in the page shows ${zoomed_markers} music-beat markers, not ${music_beats}")
  endif()

  execute_process(
    COMMAND "${CHROMIUM}" ${chromium_args} --window-size=1400,1000 --virtual-time-budget=3000
            --screenshot=${WORK_DIR}/${page}.png "file://${WORK_DIR}/${page}.html"
    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE log TIMEOUT 120)
  if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK_DIR}/${page}.png")
    message(FATAL_ERROR "chromium --screenshot failed (${rc})")
  endif()
  file(SIZE "${WORK_DIR}/${page}.png" png_bytes)
  if(png_bytes LESS 20000)
    message(FATAL_ERROR "the screenshot is suspiciously small (${png_bytes} bytes): a blank page?")
  endif()
  message(STATUS "ok ${page}: ${markers} music-beat markers, playhead ${time0} -> ${time1} s, screenshot ${WORK_DIR}/${page}.png")
endfunction()

check_page(demo)
check_page(report)
