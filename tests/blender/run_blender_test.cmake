# cmake -DCADENCE=... -DBLENDER=... -DSCRIPT=import_bvh.py -DDATABASE=... -DMUSIC=... -DWORK_DIR=... -P run_blender_test.cmake
#
# 1. `cadence dance MUSIC --db WORK_DIR/db --skeleton DATABASE/cmu_60_01.bvh -o dance.bvh`
#    (the demo's dance) on a copy of the database (the index is not written into the source tree); the
#    dance must use retargeted clips of at least two source rigs;
# 2. `cadence inspect --json dance.bvh` for the frame and joint counts our reader sees;
# 3. headless Blender imports dance.bvh with its BVH importer and checks it against the file (import_bvh.py);
#    its joint and frame counts must equal ours.
include("${CMAKE_CURRENT_LIST_DIR}/../run_steps.cmake")
skip_unless_installed(BLENDER blender "the Blender import test needs it")
copy_database("${DATABASE}" "${WORK_DIR}")

run_step(out "${CADENCE}" dance "${MUSIC}" --db "${WORK_DIR}/db" --skeleton "${DATABASE}/cmu_60_01.bvh"
    -o "${WORK_DIR}/dance.bvh" --seed 1)
if(NOT out MATCHES "segments from [0-9]+ of [0-9]+ usable clips \\(([0-9]+) rigs, ([0-9]+) retargeted" OR CMAKE_MATCH_1 LESS 2
   OR CMAKE_MATCH_2 LESS 1)
  message(FATAL_ERROR "the dance does not use retargeted clips of two or more rigs:\n${out}")
endif()
run_step(info "${CADENCE}" inspect --json "${WORK_DIR}/dance.bvh")
string(JSON frames GET "${info}" frame_count)
string(JSON joints GET "${info}" joint_count)

run_step(out "${BLENDER}" -b --factory-startup --python-exit-code 3 --python "${SCRIPT}" -- "${WORK_DIR}/dance.bvh")
message(STATUS "${out}")
if(NOT out MATCHES "blender-import: ok [^\n]*: ([0-9]+) bones, ([0-9]+) frames")
  message(FATAL_ERROR "Blender's import did not report success:\n${out}")
endif()
if(NOT CMAKE_MATCH_1 EQUAL joints OR NOT CMAKE_MATCH_2 EQUAL frames)
  message(FATAL_ERROR "Blender imported ${CMAKE_MATCH_1} bones and ${CMAKE_MATCH_2} frames; cadence reads ${joints} joints and ${frames} frames")
endif()
message(STATUS "Blender and cadence agree: ${joints} joints, ${frames} frames")
