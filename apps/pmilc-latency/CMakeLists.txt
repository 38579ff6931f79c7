# pmilc-latency: the daemon's real-time loop (pmilc::daemon ControlLoop) against the sim
# backend for a given time; prints wake-up lateness, compute time, overruns, CPU, RSS.
if(NOT TARGET pmilc_daemon)
  message(STATUS "pmilc-latency: skipped (pmilc_daemon not built)")
  return()
endif()
add_executable(pmilc-latency main.cpp timing_probe.cpp)
target_link_libraries(pmilc-latency PRIVATE pmilc::daemon pmilc_app_common pmilc_warnings)
set_target_properties(pmilc-latency PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
