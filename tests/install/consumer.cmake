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
