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

pmilc_add_gtest(test_daemon_rt SOURCES test_daemon_rt.cpp LIBS pmilc_daemon pmilc_test_support)
target_compile_definitions(test_daemon_rt PRIVATE PMILC_TEST_CONFIG="${CMAKE_CURRENT_SOURCE_DIR}/short-trial.toml")
# Issue 16: the daemon's loop and the study run one TickPipeline: same config and seed, identical trials.
pmilc_add_gtest(test_daemon_vs_study SOURCES test_daemon_vs_study.cpp LIBS pmilc_daemon)
target_compile_definitions(test_daemon_vs_study PRIVATE PMILC_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/default.toml")
include(${CMAKE_CURRENT_SOURCE_DIR}/hw/daemon_hw.cmake OPTIONAL)  # pmilcd --backend hw e2e (issue 5)
include(${CMAKE_CURRENT_SOURCE_DIR}/faults/CMakeLists.txt OPTIONAL)  # fault campaign (issue 7)
include(${CMAKE_CURRENT_SOURCE_DIR}/security/CMakeLists.txt OPTIONAL)  # security rows (issue 7)
