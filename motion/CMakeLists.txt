# cadence_motion: the BVH motion model (skeleton, reader, writer, rotations, forward kinematics).
add_library(cadence_motion
  skeleton.cpp
  rotation.cpp
  fk.cpp
  bvh.cpp
  motion_beats.cpp
  annotation.cpp
  joint_names.cpp
  retarget.cpp
  contacts.cpp
  leg_ik.cpp
  foot_skating.cpp
)
add_library(cadence::motion ALIAS cadence_motion)
target_include_directories(cadence_motion PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/cadence>)
target_compile_features(cadence_motion PUBLIC cxx_std_20)
target_link_libraries(cadence_motion PUBLIC cadence::core Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json cadence_warnings)
# FK's sin/cos run through glibc's vector math library (libmvec) on x86-64 when it is there
# (motion/fk.cpp; scalar std::sin / std::cos otherwise).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  find_library(CADENCE_LIBMVEC mvec)
  if(CADENCE_LIBMVEC)
    target_compile_definitions(cadence_motion PRIVATE CADENCE_HAVE_LIBMVEC=1)
    target_link_libraries(cadence_motion PRIVATE mvec)
  endif()
endif()
# xxHash (Debian libxxhash-dev) for the index's content hash, used header-only (XXH_INLINE_ALL in
# annotation.cpp): only its header is needed, at build time.
find_path(CADENCE_XXHASH_INCLUDE_DIR xxhash.h)
if(NOT CADENCE_XXHASH_INCLUDE_DIR)
  message(FATAL_ERROR "xxhash.h not found: install libxxhash-dev (scripts/setup.sh does)")
endif()
target_include_directories(cadence_motion PRIVATE ${CADENCE_XXHASH_INCLUDE_DIR})
set_target_properties(cadence_motion PROPERTIES EXPORT_NAME motion POSITION_INDEPENDENT_CODE ON)
install(TARGETS cadence_motion EXPORT cadenceTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
cadence_public_headers(cadence_motion motion conventions.h skeleton.h motion.h bvh.h rotation.h fk.h motion_beats.h
                       annotation.h joint_names.h retarget.h contacts.h leg_ik.h foot_skating.h)
