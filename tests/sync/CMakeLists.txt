# tests_sync: unit tests of cadence_sync on synthetic clips, plus integration tests on the bundled
# example and on ../shared (skipped with a message when it is absent).
add_executable(tests_sync
  test_time_warp.cpp
  test_blend.cpp
  test_plan.cpp
  test_dance.cpp
  test_dance_data.cpp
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
