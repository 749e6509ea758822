# Blender's own BVH importer reads what `cadence dance` writes: the bundled demo's dance (on a copy of
# examples/db: clips of four rigs retargeted onto cmu_60_01's) is imported by headless Blender (import_bvh.py), which checks
# the bones, one key per frame over the whole clip and the root's path against the file. Skipped with a
# message when blender is not installed (scripts/setup.sh test installs Debian's blender).
find_program(CADENCE_BLENDER NAMES blender)
set(blender_test "blender: the dance BVH imports with every joint and frame, root path as written")
add_test(NAME ${blender_test}
  COMMAND ${CMAKE_COMMAND}
    -DCADENCE=$<TARGET_FILE:cadence>
    -DBLENDER=${CADENCE_BLENDER}
    -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/import_bvh.py
    -DDATABASE=${PROJECT_SOURCE_DIR}/examples/db
    -DMUSIC=${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/demo
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_blender_test.cmake)
set_tests_properties(${blender_test} PROPERTIES TIMEOUT 240 SKIP_REGULAR_EXPRESSION "SKIPPED:" LABELS blender)

# The demo's scene (`cadence dance --blend`, seed 1) and `cadence scene` of the same dance: headless
# Blender opens each .blend and checks it (check_scene.py) against `cadence inspect` and `cadence analyze`: the action
# covers every frame, the sound strip, one marker per beat within half a frame, fps, the camera's view
# and one Workbench render.
set(scene_test "blender: the demo's scene has the dance, the music, a marker per beat and renders")
add_test(NAME ${scene_test}
  COMMAND ${CMAKE_COMMAND}
    -DCADENCE=$<TARGET_FILE:cadence>
    -DBLENDER=${CADENCE_BLENDER}
    -DSCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/check_scene.py
    -DDATABASE=${PROJECT_SOURCE_DIR}/examples/db
    -DMUSIC=${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/scene
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_scene_test.cmake)
set_tests_properties(${scene_test} PROPERTIES TIMEOUT 600 SKIP_REGULAR_EXPRESSION "SKIPPED:" LABELS blender)
