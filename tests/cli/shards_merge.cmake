# cmake -DEXE=cadence -DDIR=database -DWORK=scratch -P shards_merge.cmake
# A job array run locally: for N = 1..4, the N shards `cadence annotate DIR --shard I/N` run as N
# separate processes, `cadence annotate --merge` joins their parts, and the merged index must be
# byte-identical to the one-process index. Then bad merges (a missing shard, the same shard twice, a
# part of other options, of another directory, a whole index) must fail with exit code 1 and a message
# naming the problem.
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(run_ok)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL 0)
    message(FATAL_ERROR "exit code ${code}: ${ARGN}\n${out}${err}")
  endif()
endfunction()

function(run_refused regex)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT code EQUAL 1 OR NOT "${out}${err}" MATCHES "${regex}")
    message(FATAL_ERROR "expected exit code 1 and '${regex}', got ${code}: ${ARGN}\n${out}${err}")
  endif()
endfunction()

run_ok(${EXE} annotate "${DIR}" -o "${WORK}/single.json" --jobs 2)
foreach(n 1 2 3 4)
  math(EXPR last "${n} - 1")
  set(parts)
  foreach(i RANGE ${last})
    run_ok(${EXE} annotate "${DIR}" --shard ${i}/${n} -o "${WORK}/part-${n}-${i}.json" --jobs 1)
    list(APPEND parts "${WORK}/part-${n}-${i}.json")
  endforeach()
  run_ok(${EXE} annotate --merge ${parts} -o "${WORK}/merged-${n}.json")
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files "${WORK}/single.json" "${WORK}/merged-${n}.json"
                  RESULT_VARIABLE differ)
  if(NOT differ EQUAL 0)
    message(FATAL_ERROR "the merge of ${n} shards differs from the single run's index")
  endif()
  message(STATUS "${n} shard(s): merged index identical to the single run's")
endforeach()

run_refused("error: merge: missing shard\\(s\\) 1/2" ${EXE} annotate --merge "${WORK}/part-2-0.json" -o "${WORK}/bad.json")
run_refused("part-2-0.json: shard 0/2 overlaps [^\n]*part-2-0.json"
            ${EXE} annotate --merge "${WORK}/part-2-0.json" "${WORK}/part-2-0.json" "${WORK}/part-2-1.json" -o "${WORK}/bad.json")
run_ok(${EXE} annotate "${DIR}" --shard 1/2 --window-s 0.5 -o "${WORK}/other-options.json")
run_refused("other-options.json: options \\(method stpca, window_s 0.5, points joints\\) differs"
            ${EXE} annotate --merge "${WORK}/part-2-0.json" "${WORK}/other-options.json" -o "${WORK}/bad.json")
file(MAKE_DIRECTORY "${WORK}/elsewhere")
file(GLOB clips "${DIR}/*.bvh")
file(COPY ${clips} DESTINATION "${WORK}/elsewhere")
run_ok(${EXE} annotate "${WORK}/elsewhere" --shard 1/2 -o "${WORK}/other-dir.json")
run_refused("other-dir.json: directory [^\n]*elsewhere differs"
            ${EXE} annotate --merge "${WORK}/part-2-0.json" "${WORK}/other-dir.json" -o "${WORK}/bad.json")
run_refused("single.json: not a shard part"
            ${EXE} annotate --merge "${WORK}/part-2-0.json" "${WORK}/single.json" -o "${WORK}/bad.json")
if(EXISTS "${WORK}/bad.json")
  message(FATAL_ERROR "a refused merge wrote its output")
endif()
file(REMOVE_RECURSE "${WORK}")
