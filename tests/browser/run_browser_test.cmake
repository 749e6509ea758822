# cmake -DCADENCE=... -DCHROMIUM=... -DMOTION=... -DMUSIC=... -DWORK_DIR=... -P run_browser_test.cmake
#
# 1. `cadence report` writes WORK_DIR/report.html and its metrics JSON;
# 2. headless Chromium loads report.html#selftest and dumps the DOM after the page's self-test ran (it
#    counts the music-beat markers, clicks Play, waits 1.5 s, reads the playhead, collects errors);
# 3. the test checks: no page errors (window.onerror, console.error, unhandled rejections) and no
#    "Uncaught" in Chromium's console log, as many markers as the metrics JSON has music beats, the
#    playhead moved; then it takes a screenshot, WORK_DIR/report.png.
if(NOT CHROMIUM OR NOT EXISTS "${CHROMIUM}")
  message("SKIPPED: chromium is not installed (apt-get install chromium); the browser test needs it")
  return()
endif()
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

execute_process(
  COMMAND "${CADENCE}" report --motion "${MOTION}" --music "${MUSIC}" -o "${WORK_DIR}/report.html"
          --json "${WORK_DIR}/metrics.json"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cadence report failed (${rc}):\n${out}\n${err}")
endif()
file(READ "${WORK_DIR}/metrics.json" metrics)
string(JSON music_beats GET "${metrics}" music beat_count)

# A fresh profile and no background services: nothing reaches the network.
set(chromium_args --headless --no-sandbox --disable-gpu --disable-background-networking
    --disable-component-update --disable-sync --no-first-run --disable-default-apps
    --disable-extensions --autoplay-policy=no-user-gesture-required
    --user-data-dir=${WORK_DIR}/profile --enable-logging=stderr --v=0)
execute_process(
  COMMAND "${CHROMIUM}" ${chromium_args} --virtual-time-budget=10000 --dump-dom
          "file://${WORK_DIR}/report.html#selftest"
  RESULT_VARIABLE rc OUTPUT_VARIABLE dom ERROR_VARIABLE log TIMEOUT 120)
file(WRITE "${WORK_DIR}/chromium.log" "${log}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "chromium --dump-dom failed (${rc}); log in ${WORK_DIR}/chromium.log")
endif()
string(REGEX MATCH "CADENCE_SELFTEST ({[^<]*}) END_SELFTEST" found "${dom}")
if(NOT found)
  message(FATAL_ERROR "the page's self-test wrote no result (did the script fail?); log in ${WORK_DIR}/chromium.log")
endif()
set(result "${CMAKE_MATCH_1}")
message(STATUS "self-test: ${result}")

string(JSON error_count LENGTH "${result}" errors)
if(NOT error_count EQUAL 0)
  string(JSON errors GET "${result}" errors)
  message(FATAL_ERROR "page errors: ${errors}")
endif()
if(log MATCHES "Uncaught")
  message(FATAL_ERROR "uncaught exception in Chromium's console log: see ${WORK_DIR}/chromium.log")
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

execute_process(
  COMMAND "${CHROMIUM}" ${chromium_args} --window-size=1400,1000 --virtual-time-budget=3000
          --screenshot=${WORK_DIR}/report.png "file://${WORK_DIR}/report.html"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE log TIMEOUT 120)
if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK_DIR}/report.png")
  message(FATAL_ERROR "chromium --screenshot failed (${rc})")
endif()
file(SIZE "${WORK_DIR}/report.png" png_bytes)
if(png_bytes LESS 20000)
  message(FATAL_ERROR "the screenshot is suspiciously small (${png_bytes} bytes): a blank page?")
endif()
message(STATUS "ok: ${markers} music-beat markers, playhead ${time0} -> ${time1} s, screenshot ${WORK_DIR}/report.png")
