# Header-only core shared by every library: the error model and unit conversions.
add_library(cadence_core INTERFACE)
add_library(cadence::core ALIAS cadence_core)
target_include_directories(cadence_core INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cadence>)
target_compile_features(cadence_core INTERFACE cxx_std_20)
set_target_properties(cadence_core PROPERTIES EXPORT_NAME core)
install(TARGETS cadence_core EXPORT cadenceTargets)
cadence_public_headers(cadence_core core error.h units.h atomic_file.h numerics.h beat_metrics.h)
