add_executable(tests_core test_beat_metrics.cpp test_numerics.cpp test_atomic_file.cpp)
target_link_libraries(tests_core PRIVATE cadence_catch_main cadence::core cadence_warnings)
catch_discover_tests(tests_core TEST_PREFIX "core: ")
