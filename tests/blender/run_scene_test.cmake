# cmake -DCADENCE=... -DBLENDER=... -DSCRIPT=check_scene.py -DDATABASE=... -DMUSIC=... -DWORK_DIR=... -P run_scene_test.cmake
#
# 1. the demo's dance and scene: `cadence dance MUSIC --db WORK_DIR/db -o dance.bvh --seed 1 --blend
#    dance.blend --skeleton DATABASE/cmu_60_01.bvh` on a copy of the database (as examples/demo.sh);
# 2. `cadence inspect --json` of the dance and `cadence analyze --json` of the music, the references;
# 3. `cadence scene --motion dance.bvh --music MUSIC --plan dance.plan.json -o scene.blend --blender BLENDER`;
# 4. headless Blender opens dance.blend and scene.blend and checks each (check_scene.py); no temporary
#    file is left.
include("${CMAKE_CURRENT_LIST_DIR}/../run_steps.cmake")
skip_unless_installed(BLENDER blender "the Blender scene test needs it")
copy_database("${DATABASE}" "${WORK_DIR}")

run_step(out "${CADENCE}" dance "${MUSIC}" --db "${WORK_DIR}/db" -o "${WORK_DIR}/dance.bvh" --seed 1
    --skeleton "${DATABASE}/cmu_60_01.bvh" --blend "${WORK_DIR}/dance.blend" --blender "${BLENDER}")
run_step(info "${CADENCE}" inspect --json "${WORK_DIR}/dance.bvh")
file(WRITE "${WORK_DIR}/inspect.json" "${info}")
run_step(out "${CADENCE}" analyze "${MUSIC}" --json "${WORK_DIR}/analysis.json")
run_step(out "${CADENCE}" scene --motion "${WORK_DIR}/dance.bvh" --music "${MUSIC}" --plan "${WORK_DIR}/dance.plan.json"
    -o "${WORK_DIR}/scene.blend" --blender "${BLENDER}")
message(STATUS "${out}")
file(GLOB leftovers "${WORK_DIR}/.*tmp*")
if(leftovers)
  message(FATAL_ERROR "cadence scene left temporary files: ${leftovers}")
endif()

foreach(blend dance.blend scene.blend)
  run_step(out "${BLENDER}" -b "${WORK_DIR}/${blend}" --python-exit-code 3 --python "${SCRIPT}" --
      "${WORK_DIR}/inspect.json" "${WORK_DIR}/analysis.json" "${MUSIC}" "${WORK_DIR}/dance.plan.json")
  if(NOT out MATCHES "blender-scene: ok[^\n]*")
    message(FATAL_ERROR "the check of ${blend} did not report success:\n${out}")
  endif()
  message(STATUS "${blend}: ${CMAKE_MATCH_0}")
endforeach()
