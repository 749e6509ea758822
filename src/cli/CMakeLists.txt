# The `cadence` command-line tool: main.cpp plus one cmd_<name>.cpp per subcommand.
add_executable(cadence
  main.cpp
  cmd_inspect.cpp
  cmd_analyze.cpp
  cmd_beats.cpp
  cmd_annotate.cpp
  cmd_report.cpp
  cmd_dance.cpp
  cmd_retarget.cpp
  markers.cpp
  blend_scene.cpp
  cmd_scene.cpp
)
target_include_directories(cadence PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(cadence PRIVATE CADENCE_VERSION="${PROJECT_VERSION}")
# The Blender scene script (share/blender/cadence_scene.py), installed to DATADIR/cadence/blender/. The
# binary looks for it there, by the path from BINDIR to that folder, then in this source tree.
file(RELATIVE_PATH cadence_script_dir_from_bindir ${CMAKE_INSTALL_FULL_BINDIR}
     ${CMAKE_INSTALL_FULL_DATADIR}/cadence/blender)
# cadence_script_paths carries both paths to blend_scene.cpp (here and in tests_cli).
add_library(cadence_script_paths INTERFACE)
target_compile_definitions(cadence_script_paths INTERFACE
  CADENCE_SCRIPT_DIR_FROM_BINDIR="${cadence_script_dir_from_bindir}"
  CADENCE_SOURCE_SCRIPT_DIR="${PROJECT_SOURCE_DIR}/share/blender")
target_link_libraries(cadence PRIVATE cadence_script_paths)
install(FILES ${PROJECT_SOURCE_DIR}/share/blender/cadence_scene.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cadence/blender)
target_link_libraries(cadence PRIVATE cadence::core cadence::motion cadence::audio
  CLI11::CLI11 nlohmann_json::nlohmann_json cadence_warnings)
target_link_libraries(cadence PRIVATE cadence::sync)  # cmd_report
install(TARGETS cadence RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
