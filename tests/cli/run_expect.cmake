# cmake -DEXE=... -DEXPECT_CODE=N -DEXPECT_REGEX=... -DARGS="a;b;c" -P run_expect.cmake
# Runs EXE with ARGS; fails unless it exits with EXPECT_CODE and stdout + stderr match EXPECT_REGEX.
execute_process(COMMAND ${EXE} ${ARGS} RESULT_VARIABLE code OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(all "${out}${err}")
if(NOT code STREQUAL EXPECT_CODE)
  message(FATAL_ERROR "expected exit code ${EXPECT_CODE}, got ${code}\n--- output:\n${all}")
endif()
if(NOT all MATCHES "${EXPECT_REGEX}")
  message(FATAL_ERROR "output does not match '${EXPECT_REGEX}'\n--- output:\n${all}")
endif()
message(STATUS "exit code ${code}, output matches")
