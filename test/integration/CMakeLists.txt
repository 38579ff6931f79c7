# Integration tests of pmilcd: the real binary (Python drivers) and the daemon library
# (RT-thread allocation count). Short trials (T = 0.5 s) keep the whole set < 1 min.
if(NOT TARGET pmilcd)
  message(STATUS "integration tests: skipped (pmilcd not built)")
  return()
endif()
set(_cases ${CMAKE_CURRENT_SOURCE_DIR}/daemon_cases.py)
set(_work ${CMAKE_CURRENT_BINARY_DIR}/work)
foreach(c resume sigkill corrupt mismatch bad_input)
  add_test(NAME pmilcd_${c}
           COMMAND ${PMILC_PYTHON} ${_cases} ${c} $<TARGET_FILE:pmilcd> ${CMAKE_CURRENT_SOURCE_DIR} ${_work})
  set_tests_properties(pmilcd_${c} PROPERTIES TIMEOUT 90)
endforeach()
# Each driver case owns a subdirectory of work/; they may run in parallel.

add_test(NAME pmilcd_netns_lcm_subscribers
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_daemon.sh $<TARGET_FILE:pmilcd> ${PMILC_PYTHON}
                 ${PMILC_LCM_PYTHON_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/short-trial.toml ${_work}/netns)
# RUN_SERIAL: its timing bounds should not compete with our own parallel tests.
set_tests_properties(pmilcd_netns_lcm_subscribers PROPERTIES TIMEOUT 90 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)

# --realtime: the I/O threads at realtime.io_priority below the loop's (sim and hw-over-LCM against
# pmilc-rig; the refused case without CAP_SYS_NICE; io_priority ≥ priority refused). ≈ 6 s.
if(DEFINED PMILC_LCM_PYTHON_DIR AND DEFINED PMILC_IO_LCM_PYTHON_DIR)
  add_test(NAME pmilcd_rt_io_threads
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns-run.sh ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/rt_threads_cases.py
                   $<TARGET_FILE:pmilcd> ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/short-trial.toml
                   ${CMAKE_CURRENT_SOURCE_DIR}/hw/daemon-hw.toml ${_work}/rt_threads)
  set_tests_properties(pmilcd_rt_io_threads PROPERTIES TIMEOUT 90 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_LCM_PYTHON_DIR}:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
# scripts/stress-campaign.sh in seconds (the long campaign is not in CI): its checks on canned output,
# then 3 s of stress-ng CPU hogs and 3 s of LCM garbage on the sim backend, 1 s calm after each. ≈ 15 s.
add_test(NAME stress_campaign_smoke COMMAND ${PROJECT_SOURCE_DIR}/scripts/stress-campaign.sh 3 ${CMAKE_BINARY_DIR})
set_tests_properties(stress_campaign_smoke PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
  ENVIRONMENT "CALM_S=1;BACKENDS=sim;STRESSORS=cpu,lcm-flood;STRICT_SAVES=0;WORK=${_work}/stress_campaign")
# STRICT_SAVES=0: under CI load a 0.5 s trial can end while the previous save is still in fsync; pmilcd
# counts and reports that skipped snapshot (a figure here); the long campaign fails on it.
pmilc_add_gtest(test_trip_note SOURCES test_trip_note.cpp LIBS pmilc_daemon)  # the trip event names its stall
pmilc_add_gtest(test_daemon_rt SOURCES test_daemon_rt.cpp LIBS pmilc_daemon pmilc_test_support)
target_compile_definitions(test_daemon_rt PRIVATE PMILC_TEST_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/short-trial.toml")
# Issue 16: the daemon's loop and the study run one TickPipeline: same config and seed, identical trials.
pmilc_add_gtest(test_daemon_vs_study SOURCES test_daemon_vs_study.cpp LIBS pmilc_daemon)
target_compile_definitions(test_daemon_vs_study PRIVATE PMILC_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/default.toml")
include(${CMAKE_CURRENT_SOURCE_DIR}/hw/daemon_hw.cmake OPTIONAL)  # pmilcd --backend hw e2e (issue 5)
include(${CMAKE_CURRENT_SOURCE_DIR}/faults/CMakeLists.txt OPTIONAL)  # fault campaign (issue 7)
include(${CMAKE_CURRENT_SOURCE_DIR}/security/CMakeLists.txt OPTIONAL)  # security rows (issue 7)
