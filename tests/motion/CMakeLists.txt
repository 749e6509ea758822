# tests_motion: unit tests of cadence_motion (fixtures in tests/data) plus the ../shared clip checks.
add_executable(tests_motion
  test_skeleton.cpp
  test_rotation.cpp
  test_fk.cpp
  test_bvh.cpp
  test_shared_clips.cpp
  test_motion_beats.cpp
  test_annotation.cpp
  test_beats_shared.cpp
  test_retarget.cpp
  test_contacts.cpp
  test_leg_ik.cpp
  test_foot_skating.cpp
  test_feet_shared.cpp
)
target_link_libraries(tests_motion PRIVATE cadence::motion cadence_catch_main nlohmann_json::nlohmann_json cadence_warnings)
catch_discover_tests(tests_motion)
