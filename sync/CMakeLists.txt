# cadence_sync: segments, time warping, blending, dance planning, alignment metrics, reports.
add_library(cadence_sync
  time_warp.cpp
  blend.cpp
  segments.cpp
  plan.cpp
  dance.cpp
  alignment.cpp
  variety.cpp
)
add_library(cadence::sync ALIAS cadence_sync)
target_include_directories(cadence_sync PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cadence>)
target_compile_features(cadence_sync PUBLIC cxx_std_20)
target_link_libraries(cadence_sync PUBLIC cadence::motion cadence::audio
  PRIVATE nlohmann_json::nlohmann_json cadence_warnings)
set_target_properties(cadence_sync PROPERTIES EXPORT_NAME sync POSITION_INDEPENDENT_CODE ON)
install(TARGETS cadence_sync EXPORT cadenceTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES segments.h time_warp.h blend.h plan.h dance.h alignment.h variety.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cadence/sync)

# ---- report (issue 6): metrics.{h,cpp}, report.{h,cpp} and the HTML template, embedded at build time
# as a C++ raw string (sync/embed_template.cmake), so the page needs no file beside the binary.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/report_template.html
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp -DNAME=kReportTemplate
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_template.cmake
  DEPENDS report_template.html embed_template.cmake
  COMMENT "Embedding the report's HTML template")
target_sources(cadence_sync PRIVATE metrics.cpp report.cpp ${CMAKE_CURRENT_BINARY_DIR}/report_template.cpp)
install(FILES metrics.h report.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cadence/sync)
# ---- end report
