# cmake -P script behind the install.consumer test (see CMakeLists.txt beside it).
include("${CMAKE_CURRENT_LIST_DIR}/../run_steps.cmake")
file(REMOVE_RECURSE ${WORK_DIR})
run_step(out ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix)
# Exactly the public headers are installed (the list cadence_public_headers() wrote at configure time).
file(STRINGS ${BUILD_DIR}/public_headers.txt expected)
file(GLOB_RECURSE installed RELATIVE ${WORK_DIR}/prefix/include/cadence ${WORK_DIR}/prefix/include/cadence/*)
list(SORT expected)
list(SORT installed)
if(NOT installed STREQUAL expected)
  message(FATAL_ERROR "installed headers differ from the public list:\ninstalled: ${installed}\nexpected: ${expected}")
endif()
run_step(out ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples/consumer -B ${WORK_DIR}/build
    -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_BUILD_TYPE=Release)
run_step(out ${CMAKE_COMMAND} --build ${WORK_DIR}/build)
run_step(out ${WORK_DIR}/build/clip_tempo ${SOURCE_DIR}/examples/db/02_01.bvh
    ${SOURCE_DIR}/examples/music/dev_hiphop_90.wav)
message("${out}")

# The installed `cadence` runs the installed Blender scene script (PREFIX/share/cadence/blender/): a
# stand-in Blender prints the arguments it was given and fails, and the error shows them.
file(WRITE ${WORK_DIR}/fake-blender "#!/bin/sh\necho \"args: $*\"\nexit 9\n")
file(CHMOD ${WORK_DIR}/fake-blender PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE)
execute_process(COMMAND ${WORK_DIR}/prefix/bin/cadence scene --motion ${SOURCE_DIR}/examples/db/02_01.bvh
    --music ${SOURCE_DIR}/examples/music/dev_hiphop_90.wav -o ${WORK_DIR}/scene.blend
    --blender ${WORK_DIR}/fake-blender RESULT_VARIABLE rc OUTPUT_VARIABLE scene_out ERROR_VARIABLE scene_err)
if(NOT rc EQUAL 1 OR NOT scene_err MATCHES "--python [^ ]*/prefix/share/cadence/blender/cadence_scene.py")
  message(FATAL_ERROR "the installed cadence did not run the installed scene script (exit ${rc}):\n${scene_err}")
endif()
message("installed scene script found: ${CMAKE_MATCH_0}")
