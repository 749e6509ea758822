# Installs the project into a temporary prefix, builds examples/consumer against it with
# find_package(cadence), and runs it on a bundled clip and song; checks the installed cadence runs the
# installed Blender scene script.
add_test(NAME install.consumer
  COMMAND ${CMAKE_COMMAND}
    -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work -DCXX=${CMAKE_CXX_COMPILER}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer.cmake)
set_tests_properties(install.consumer PROPERTIES LABELS "install;slow"
  PASS_REGULAR_EXPRESSION "motion tempo [0-9.]+ BPM, [0-9]+ beats.*music tempo [0-9.]+ BPM.*installed scene script found")
