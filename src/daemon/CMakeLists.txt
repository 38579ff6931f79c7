# pmilc_daemon: the real-time daemon as a library (config sections, control loop,
# persistence/telemetry workers, command handling); apps/pmilcd is its thin main.
if(NOT TARGET pmilc_telemetry OR NOT TARGET pmilc::study)
  message(STATUS "pmilc_daemon: skipped (needs pmilc_telemetry and pmilc::study)")
  return()
endif()
add_library(pmilc_daemon STATIC
  daemon_config.cpp
  settings_hash.cpp
  control_loop.cpp
  loop_setup.cpp
  state_store.cpp
  hmac_sha256.cpp
  command_auth.cpp
  persistence_worker.cpp
  telemetry_worker.cpp
  trip_note.cpp
  identify_mode.cpp
  daemon.cpp)
add_library(pmilc::daemon ALIAS pmilc_daemon)
pmilc_gcc_vptr_pmf_workaround(telemetry_worker.cpp)  # lcm-cpp member subscribe (cmake/PmilcWarnings.cmake)
target_include_directories(pmilc_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_daemon PUBLIC pmilc::config pmilc::laws pmilc_theta pmilc_pipeline pmilc::study pmilc::sim pmilc_runtime pmilc_supervisor
                      pmilc_persistence pmilc_telemetry pmilc::identify
                      pmilc_hw  # by name: src/hw is added after src/daemon
                      PRIVATE pmilc_warnings)
