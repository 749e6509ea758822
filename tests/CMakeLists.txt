# One Catch2 test executable per library (tests_motion, tests_audio, tests_sync, tests_cli), each
# discovered by CTest. Tests that need ../shared (beside the repository) skip with a message without it.
find_package(Catch2 2 REQUIRED)
include(Catch)

add_library(cadence_catch_main OBJECT catch_main.cpp)
target_link_libraries(cadence_catch_main PUBLIC Catch2::Catch2)
target_include_directories(cadence_catch_main PUBLIC ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(cadence_catch_main PUBLIC
  CADENCE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CADENCE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")

add_subdirectory(core)
add_subdirectory(motion)
add_subdirectory(audio)
add_subdirectory(sync)
add_subdirectory(cli)
add_subdirectory(browser)
add_subdirectory(blender)
add_subdirectory(install)
