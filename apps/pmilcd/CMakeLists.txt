# pmilcd: the daemon's thin main over pmilc::daemon.
if(NOT TARGET pmilc::daemon)
  message(STATUS "pmilcd: skipped (pmilc::daemon not built)")
  return()
endif()
add_executable(pmilcd main.cpp stop_signals.cpp)
target_link_libraries(pmilcd PRIVATE pmilc::daemon pmilc_app_common pmilc_warnings)
target_compile_definitions(pmilcd PRIVATE PMILC_VERSION_STRING="${PROJECT_VERSION}")
