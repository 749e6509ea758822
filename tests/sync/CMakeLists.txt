# tests_sync: unit tests of sync/'s libraries on synthetic clips (folders mirror sync/), plus integration
# tests on the bundled example and on ../shared (skipped with a message when it is absent).
add_executable(tests_sync
  synth/test_time_warp.cpp
  synth/test_blend.cpp
  synth/test_plan.cpp
  synth/test_dance.cpp
  synth/test_dance_data.cpp
  synth/test_foot_ik.cpp
  eval/test_metrics.cpp
  eval/test_variety.cpp
  eval/test_retarget_feet.cpp
  preview/test_report.cpp
  preview/test_report_feet.cpp
  io/test_plan_file.cpp
)
target_link_libraries(tests_sync PRIVATE cadence::sync cadence_catch_main cadence_warnings nlohmann_json::nlohmann_json)
catch_discover_tests(tests_sync)

# `cadence dance` end to end on the bundled example (scratch outputs in the build tree).
add_test(NAME cli_dance_example
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/dance.bvh --seed 1)
set_tests_properties(cli_dance_example PROPERTIES
  PASS_REGULAR_EXPRESSION "alignment \\(stpca, re-detected on the written BVH\\).*wrote .*dance.bvh")
# The skating line (dance and sources) with the foot IK stage turned off.
add_test(NAME cli_dance_no_foot_ik
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_no_ik_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/dance_no_ik.bvh
          --seed 1 --no-foot-ik)
set_tests_properties(cli_dance_no_foot_ik PROPERTIES
  PASS_REGULAR_EXPRESSION "foot skating \\(Lodge ratio, EDGE PFC\\): ratio [0-9.]+ \\(sources [0-9.]+\\), PFC [0-9.]+ \\(sources [0-9.]+\\)")
# A foot held across a junction slides over its contact with --foot-slide-max; the summary counts the moves.
add_test(NAME cli_dance_foot_slide
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_slide_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/dance_slide.bvh
          --seed 1 --foot-slide-max 0.3)
set_tests_properties(cli_dance_foot_slide PROPERTIES
  PASS_REGULAR_EXPRESSION "feet held across junctions: [1-9][0-9]* slid \\(up to 0\\.[0-9]+ m/s\\), [0-9]+ released")
add_test(NAME cli_dance_bad_music
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.beats --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/bad.bvh)
set_tests_properties(cli_dance_bad_music PROPERTIES PASS_REGULAR_EXPRESSION "error: .*dev_hiphop_90\\.beats")
