# Public headers: the only headers installed. Each library lists its own with cadence_public_headers();
# every other header stays private beside its .cpp. cadence_check_public_headers() (top level, after
# every library) compiles each public header on its own (one generated translation unit per header,
# target cadence_header_check) and writes the list to ${PROJECT_BINARY_DIR}/public_headers.txt, which
# the install test compares with what was installed.

# cadence_public_headers(<target> <include dir, e.g. sync/synth> <header>...)
function(cadence_public_headers target dir)
  install(FILES ${ARGN} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cadence/${dir})
  foreach(header IN LISTS ARGN)
    get_filename_component(name ${header} NAME)  # installed flat into dir
    set_property(GLOBAL APPEND PROPERTY CADENCE_PUBLIC_HEADERS "${dir}/${name}")
    set_property(GLOBAL APPEND PROPERTY CADENCE_PUBLIC_HEADER_TARGETS "${target}")
  endforeach()
endfunction()

function(cadence_check_public_headers)
  get_property(headers GLOBAL PROPERTY CADENCE_PUBLIC_HEADERS)
  get_property(targets GLOBAL PROPERTY CADENCE_PUBLIC_HEADER_TARGETS)
  list(REMOVE_DUPLICATES targets)
  list(SORT headers)
  string(REPLACE ";" "\n" text "${headers}")
  file(WRITE ${PROJECT_BINARY_DIR}/public_headers.txt "${text}\n")
  set(sources)
  foreach(header IN LISTS headers)
    string(MAKE_C_IDENTIFIER "${header}" name)
    set(source ${PROJECT_BINARY_DIR}/header_check/${name}.cpp)
    file(CONFIGURE OUTPUT ${source} CONTENT "#include \"${header}\"  // compiles on its own\n")
    list(APPEND sources ${source})
  endforeach()
  add_library(cadence_header_check OBJECT ${sources})
  target_link_libraries(cadence_header_check PRIVATE ${targets} cadence_warnings)
endfunction()
