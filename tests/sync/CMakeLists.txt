# tests_sync: unit tests of cadence_sync on synthetic clips, plus integration tests on the bundled
# example and on ../shared (skipped with a message when it is absent).
add_executable(tests_sync
  test_time_warp.cpp
  test_blend.cpp
  test_plan.cpp
  test_dance.cpp
  test_dance_data.cpp
  test_retarget_feet.cpp
)
target_link_libraries(tests_sync PRIVATE cadence::sync cadence_catch_main cadence_warnings)
catch_discover_tests(tests_sync)

# ---- report (issue 6): metrics and report tests. If tests_sync is defined above, this block only adds
# its sources; otherwise it defines the executable (move the definition above when adding one).
if(NOT TARGET tests_sync)
  add_executable(tests_sync)
  target_link_libraries(tests_sync PRIVATE cadence::sync cadence_catch_main cadence_warnings)
  catch_discover_tests(tests_sync)
endif()
target_sources(tests_sync PRIVATE test_metrics.cpp test_report.cpp)
target_link_libraries(tests_sync PRIVATE nlohmann_json::nlohmann_json)
# ---- end report

# `cadence dance` end to end on the bundled example (scratch outputs in the build tree).
add_test(NAME cli_dance_example
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/dance.bvh --seed 1)
set_tests_properties(cli_dance_example PROPERTIES
  PASS_REGULAR_EXPRESSION "alignment \\(stpca, re-detected on the written BVH\\).*wrote .*dance.bvh")
add_test(NAME cli_dance_bad_music
  COMMAND cadence dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.beats --db ${PROJECT_SOURCE_DIR}/examples/db
          --index ${CMAKE_CURRENT_BINARY_DIR}/dance_index.json -o ${CMAKE_CURRENT_BINARY_DIR}/bad.bvh)
set_tests_properties(cli_dance_bad_music PROPERTIES PASS_REGULAR_EXPRESSION "error: .*dev_hiphop_90\\.beats")
