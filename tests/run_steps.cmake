# Steps shared by the `cmake -P` test scripts (tests/browser, tests/blender, tests/install): include() it.
#
# skip_unless_installed(VAR package what): when the tool path in VAR is unset or missing, prints
#   "SKIPPED: ..." (the tests' SKIP_REGULAR_EXPRESSION) and returns from the including script.
# copy_database(database work_dir): a fresh work_dir/db holding database/*.bvh, so `cadence dance` writes
#   its index there and not into the source tree.
# run_step(out_var command...): runs the command; stops the test with its output when it fails, else
#   sets out_var to its standard output.
macro(skip_unless_installed var package what)
  if(NOT ${var} OR NOT EXISTS "${${var}}")
    message("SKIPPED: ${package} is not installed (apt-get install ${package}); ${what}")
    return()
  endif()
endmacro()

function(copy_database database work_dir)
  file(REMOVE_RECURSE "${work_dir}")
  file(MAKE_DIRECTORY "${work_dir}/db")
  file(GLOB clips "${database}/*.bvh")
  file(COPY ${clips} DESTINATION "${work_dir}/db")
endfunction()

function(run_step out_var)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()
