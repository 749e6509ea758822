# tests_cli: the subcommands' option parsing and output (Catch2), and CTest entries that run the
# `cadence` binary on tiny fixtures and check its exit code and output.
add_executable(tests_cli
  cli_fixture.h
  test_inspect.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_inspect.cpp
  test_beats.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_beats.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_annotate.cpp
  test_retarget.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_retarget.cpp
  test_markers.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/markers.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_analyze.cpp
  test_analyze.cpp
  test_scene.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/blend_scene.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_scene.cpp
  two_part_song.h
  test_dance.cpp
  ${PROJECT_SOURCE_DIR}/src/cli/cmd_dance.cpp
)
target_include_directories(tests_cli PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(tests_cli PRIVATE cadence::motion cadence::audio cadence::sync cadence_script_paths
  cadence_catch_main CLI11::CLI11
  nlohmann_json::nlohmann_json cadence_warnings)
catch_discover_tests(tests_cli)

# cadence_cli_test(NAME EXIT_CODE REGEX ARGS...): runs `cadence ARGS...`, passes when it exits with
# EXIT_CODE and its stdout + stderr match REGEX (run_expect.cmake checks both).
function(cadence_cli_test name exit_code regex)
  add_test(NAME cli.${name}
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:cadence> -DEXPECT_CODE=${exit_code} "-DEXPECT_REGEX=${regex}"
            "-DARGS=${ARGN}" -P ${CMAKE_CURRENT_SOURCE_DIR}/run_expect.cmake
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
endfunction()

set(fixtures ${PROJECT_SOURCE_DIR}/tests/data)
cadence_cli_test(help 0 "Subcommands:.*inspect" --help)
cadence_cli_test(version 0 "cadence [0-9]+\\.[0-9]+\\.[0-9]+" --version)
cadence_cli_test(no_subcommand 2 "subcommand" )
cadence_cli_test(inspect_text 0 "joints: +2 .*frames: +3.*frame time: +0\\.0333333 s.*Hips.*Chest"
  inspect ${fixtures}/two_joint.bvh)
cadence_cli_test(inspect_json 0 "\"frame_count\": 3,.*\"frame_time_s\": 0\\.0333333,.*\"joint_count\": 2,"
  inspect --json ${fixtures}/two_joint.bvh)
cadence_cli_test(inspect_mixed_orders 0 "rotation orders: ZYX x19, ZXY x12"
  inspect ${PROJECT_SOURCE_DIR}/examples/db/131_01.bvh)
cadence_cli_test(inspect_parse_error 1 "error: [^\n]*bad_few_numbers\\.bvh:20: frame 2: expected 9 numbers, found 8"
  inspect ${fixtures}/bad_few_numbers.bvh)
cadence_cli_test(inspect_missing_file 1 "error: [^\n]*no_such\\.bvh: cannot open"
  inspect ${fixtures}/no_such.bvh)
cadence_cli_test(inspect_missing_argument 2 "file is required" inspect)
cadence_cli_test(inspect_unknown_option 2 "--frobnicate" inspect --frobnicate ${fixtures}/two_joint.bvh)
cadence_cli_test(beats_text 0 "method: +stpca \\(PC[1-3]\\).*tempo: +[0-9.]+ BPM, confidence [01]\\.[0-9]+"
  beats ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh)
cadence_cli_test(beats_json_stdout 0 "\"beat_frames\": \\[.*\"tempo_bpm\": [0-9.]+"
  beats --json - --method velocity ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh)
cadence_cli_test(beats_bad_method 2 "error: beats: --method pca"
  beats --method pca ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh)
cadence_cli_test(beats_missing_file 1 "error: [^\n]*no_such\\.bvh: cannot open" beats ${fixtures}/no_such.bvh)
cadence_cli_test(annotate_examples 0 "failed 0 of 6 clips"
  annotate ${PROJECT_SOURCE_DIR}/examples/db -o ${CMAKE_CURRENT_BINARY_DIR}/examples_index.json --jobs 2)
cadence_cli_test(annotate_output_is_bvh 2 "error: annotate: -o [^\n]*02_01\\.bvh must not be a \\.bvh file"
  annotate ${PROJECT_SOURCE_DIR}/examples/db -o ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh)
cadence_cli_test(annotate_missing_dir 1 "error: [^\n]*no_such_dir: not a directory" annotate ${fixtures}/no_such_dir)
cadence_cli_test(annotate_bad_shard 2 "error: annotate: --shard expects I/N with 0 <= I < N, found '4/4'"
  annotate ${PROJECT_SOURCE_DIR}/examples/db --shard 4/4 -o ${CMAKE_CURRENT_BINARY_DIR}/part.json)
cadence_cli_test(annotate_bad_points 2 "error: annotate: --points must be joints or roles"
  annotate ${PROJECT_SOURCE_DIR}/examples/db --points bones -o ${CMAKE_CURRENT_BINARY_DIR}/points.json)
cadence_cli_test(annotate_shard_needs_output 2 "error: annotate: --shard needs -o"
  annotate ${PROJECT_SOURCE_DIR}/examples/db --shard 0/2)
cadence_cli_test(annotate_merge_needs_output 2 "error: annotate: --merge needs -o"
  annotate --merge ${CMAKE_CURRENT_BINARY_DIR}/part.json)
# Shards 1/1 .. 4/4 as concurrent processes, merged == the single run's index; bad merges refused.
add_test(NAME cli.annotate_shards_merge
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:cadence> -DDIR=${PROJECT_SOURCE_DIR}/examples/db
          -DWORK=${CMAKE_CURRENT_BINARY_DIR}/shards_merge -P ${CMAKE_CURRENT_SOURCE_DIR}/shards_merge.cmake)
# retarget: a clip onto another rig; bad rigs and maps exit 1 naming the file and line.
cadence_cli_test(retarget_examples 0 "02_01\\.bvh -> [^\n]*retarget_02_01\\.bvh: 343 frames on the 31-joint rig.*families: +cgspeed/mixamo/motionbuilder -> cmu-asf-bone-ends"
  retarget ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh --to ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  -o ${CMAKE_CURRENT_BINARY_DIR}/retarget_02_01.bvh)
cadence_cli_test(retarget_unmappable_rig 1 "error: [^\n]*two_joint\\.bvh:2: cannot retarget: no joint found for [^\n]*left_thigh"
  retarget ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh --to ${fixtures}/two_joint.bvh -o ${CMAKE_CURRENT_BINARY_DIR}/retarget_bad.bvh)
cadence_cli_test(retarget_map_unknown_joint 1 "error: [^\n]*joint_map_unknown\\.txt:3: output joint 'no_such_joint' is not a joint of the output rig"
  retarget ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh --to ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  -o ${CMAKE_CURRENT_BINARY_DIR}/retarget_bad.bvh --joint-map ${fixtures}/joint_map_unknown.txt)
cadence_cli_test(retarget_map_two_sources 1 "error: [^\n]*joint_map_duplicate\\.txt:3: output joint 'lhipjoint' is already mapped on line 2"
  retarget ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh --to ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  -o ${CMAKE_CURRENT_BINARY_DIR}/retarget_bad.bvh --joint-map ${fixtures}/joint_map_duplicate.txt)
cadence_cli_test(retarget_missing_to 2 "--to is required" retarget ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh -o x.bvh)
cadence_cli_test(scene_missing_blender 1 "error: scene: --blender [^\n]*no_such_blender: not an executable file"
  scene --motion ${PROJECT_SOURCE_DIR}/examples/db/02_01.bvh --music ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav
  -o ${CMAKE_CURRENT_BINARY_DIR}/no_scene.blend --blender ${fixtures}/no_such_blender)
# dance on a mixed-rig database: an output rig no clip maps onto skips every clip and exits 1 (no
# usable clips), the error naming the first skipped clips and the joint roles missing.
cadence_cli_test(dance_unmappable_rig 1 "error: no usable clips[^\n]*maps onto the --skeleton file; 02_01\\.bvh: skipped, [^\n]*do not map onto it: no joint for [^\n]*in the output rig[^\n]*and 3 more"
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
  --index ${CMAKE_CURRENT_BINARY_DIR}/dance_unmappable_index.json --skeleton ${fixtures}/two_joint.bvh
  -o ${CMAKE_CURRENT_BINARY_DIR}/dance_unmappable.bvh)
# dance --joint-map: a database whose only clip (cmu_60_01 with its joints renamed j0, j1, ...) maps onto the
# output skeleton (cmu_60_01's) only with the map; without it nothing is usable.
set(renamed_dir ${CMAKE_CURRENT_BINARY_DIR}/dance_renamed)
add_test(NAME cli.dance_renamed_rig_setup
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh -DOUT_DIR=${renamed_dir}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/renamed_rig.cmake)
set_tests_properties(cli.dance_renamed_rig_setup PROPERTIES FIXTURES_SETUP dance_renamed_rig)
cadence_cli_test(dance_joint_map 0 "database: 1 usable clips of 1 \\(1 rig, 1 retargeted onto the output skeleton; 0 skipped\\).*dance: "
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${renamed_dir}/db
  --index ${renamed_dir}/index.json --skeleton ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  --joint-map ${renamed_dir}/renamed.map -o ${renamed_dir}/dance.bvh)
cadence_cli_test(dance_without_joint_map 1 "error: no usable clips[^\n]*renamed\\.bvh: skipped, [^\n]*do not map onto it: no joint for [^\n]*in the clip's rig"
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${renamed_dir}/db
  --index ${renamed_dir}/no_map_index.json --skeleton ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  -o ${renamed_dir}/no_dance.bvh)
cadence_cli_test(dance_joint_map_unknown_joint 1 "error: [^\n]*joint_map_unknown\\.txt:3: output joint 'no_such_joint' is not a joint of the output rig"
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${renamed_dir}/db
  --index ${renamed_dir}/bad_map_index.json --skeleton ${PROJECT_SOURCE_DIR}/examples/db/cmu_60_01.bvh
  --joint-map ${fixtures}/joint_map_unknown.txt -o ${renamed_dir}/bad_map_dance.bvh)
set_tests_properties(cli.dance_joint_map cli.dance_without_joint_map cli.dance_joint_map_unknown_joint
  PROPERTIES FIXTURES_REQUIRED dance_renamed_rig)
cadence_cli_test(analyze_sections 0 "sections: [0-9]+ \\(A at 0\\.00 s"
  analyze ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav)
cadence_cli_test(dance_bad_junction_weight 2 "--junction-weight"
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
  -o ${CMAKE_CURRENT_BINARY_DIR}/no_dance.bvh --repeat-sections --junction-weight -1)
cadence_cli_test(dance_blend_missing_blender 1 "error: dance: --blender [^\n]*no_such_blender: not an executable file"
  dance ${PROJECT_SOURCE_DIR}/examples/music/dev_hiphop_90.wav --db ${PROJECT_SOURCE_DIR}/examples/db
  -o ${CMAKE_CURRENT_BINARY_DIR}/no_dance.bvh --blend ${CMAKE_CURRENT_BINARY_DIR}/no_dance.blend
  --blender ${fixtures}/no_such_blender)
