# sync/: four libraries whose dependencies point one way (docs/architecture.md):
#   eval/    cadence::eval     alignment checks and quality metrics of a motion (uses motion only)
#   synth/   cadence::synth    rigs, beat graph, plan, time warp, blend, render (no file I/O, no JSON; uses eval)
#   preview/ cadence::preview  the HTML alignment report (uses synth, eval, audio)
#   io/      cadence::sync_io  the plan file (written and read by one unit) and the database loader
# cadence::sync is all four.
include(${PROJECT_SOURCE_DIR}/cmake/CadenceLibrary.cmake)

cadence_library(eval eval eval/metrics.cpp eval/alignment.cpp eval/variety.cpp)
target_link_libraries(cadence_eval PUBLIC cadence::motion PRIVATE nlohmann_json::nlohmann_json)
cadence_public_headers(cadence_eval sync/eval eval/metrics.h eval/alignment.h eval/variety.h)

# Private headers (beside their .cpp, not installed): synth/render.h, synth/blend.h, synth/foot_ik.h.
cadence_library(synth synth synth/rig.cpp synth/time_warp.cpp synth/blend.cpp synth/segments.cpp synth/plan.cpp
                synth/render.cpp synth/foot_ik.cpp synth/dance.cpp)
target_link_libraries(cadence_synth PUBLIC cadence::motion PRIVATE cadence::eval)
cadence_public_headers(cadence_synth sync/synth synth/rig.h synth/segments.h synth/time_warp.h synth/plan.h
                       synth/dance.h)

# The report's HTML template is embedded at build time as a C++ raw string (preview/embed_template.cmake),
# so the page needs no file beside the binary.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/preview/report_template.html
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp -DNAME=kReportTemplate
          -P ${CMAKE_CURRENT_SOURCE_DIR}/preview/embed_template.cmake
  DEPENDS preview/report_template.html preview/embed_template.cmake
  COMMENT "Embedding the report's HTML template")
cadence_library(preview preview preview/report.cpp ${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp)
target_link_libraries(cadence_preview PUBLIC cadence::synth cadence::eval cadence::audio
  PRIVATE nlohmann_json::nlohmann_json)
cadence_public_headers(cadence_preview sync/preview preview/report.h)

cadence_library(sync_io sync_io io/plan_file.cpp io/clip_database.cpp)
target_link_libraries(cadence_sync_io PUBLIC cadence::synth cadence::preview PRIVATE nlohmann_json::nlohmann_json)
cadence_public_headers(cadence_sync_io sync/io io/plan_file.h io/clip_database.h)

add_library(cadence_sync INTERFACE)
add_library(cadence::sync ALIAS cadence_sync)
target_link_libraries(cadence_sync INTERFACE cadence::eval cadence::synth cadence::preview cadence::sync_io)
set_target_properties(cadence_sync PROPERTIES EXPORT_NAME sync)
install(TARGETS cadence_sync EXPORT cadenceTargets)
