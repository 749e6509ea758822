# cadence_library(<name> <export name> <source>...): a static library of ours, cadence_<name>
# (alias cadence::<export name>), with the repository root on its include path (installed: include/cadence),
# C++20, our warnings, exported in cadenceTargets.
function(cadence_library name export_name)
  add_library(cadence_${name} ${ARGN})
  add_library(cadence::${export_name} ALIAS cadence_${name})
  target_include_directories(cadence_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cadence>)
  target_compile_features(cadence_${name} PUBLIC cxx_std_20)
  target_link_libraries(cadence_${name} PRIVATE cadence_warnings)
  set_target_properties(cadence_${name} PROPERTIES EXPORT_NAME ${export_name} POSITION_INDEPENDENT_CODE ON)
  install(TARGETS cadence_${name} EXPORT cadenceTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
