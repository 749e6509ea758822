# The `cadence` command-line tool: main.cpp plus one cmd_<name>.cpp per subcommand.
add_executable(cadence
  main.cpp
  cmd_inspect.cpp
  cmd_analyze.cpp
  cmd_beats.cpp
  cmd_annotate.cpp
  cmd_report.cpp
  cmd_dance.cpp
  markers.cpp
)
target_include_directories(cadence PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(cadence PRIVATE CADENCE_VERSION="${PROJECT_VERSION}")
target_link_libraries(cadence PRIVATE cadence::core cadence::motion cadence::audio
  CLI11::CLI11 nlohmann_json::nlohmann_json cadence_warnings)
target_link_libraries(cadence PRIVATE cadence::sync)  # cmd_report
install(TARGETS cadence RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
