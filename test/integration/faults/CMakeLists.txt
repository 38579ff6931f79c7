# Fault campaign of issue 7 through the real pmilcd (fault_campaign.py; docs/safety.md §5).
# Included from test/integration/CMakeLists.txt, where pmilcd exists. Every case runs in a
# private network + mount namespace and is skipped (77) where unshare is refused.
# The RT → persistence snapshot hand-over (ControlLoop::acquire_snapshot), in-process.
if(TARGET pmilc_daemon)
  pmilc_add_gtest(test_snapshot_handover SOURCES ${CMAKE_CURRENT_LIST_DIR}/test_snapshot_handover.cpp
                  LIBS pmilc_daemon pmilc::study)
  target_compile_definitions(test_snapshot_handover PRIVATE
                             PMILC_TEST_CONFIG="${CMAKE_CURRENT_LIST_DIR}/../short-trial.toml")
endif()
if(NOT DEFINED PMILC_LCM_PYTHON_DIR)
  message(STATUS "fault campaign: skipped (generated LCM Python package not available)")
  return()
endif()
# LD_PRELOAD shim that steps the process's CLOCK_REALTIME (clock_jump case).
add_library(pmilc_clock_jump_shim MODULE ${CMAKE_CURRENT_LIST_DIR}/clock_jump_shim.cpp)
target_link_libraries(pmilc_clock_jump_shim PRIVATE ${CMAKE_DL_LIBS})
set(_fc ${CMAKE_CURRENT_LIST_DIR}/fault_campaign.py)
set(_fc_cases fault_nan fault_out_of_range fault_dropout fault_dropout_fd_bridged fault_spike_small fault_stuck fault_valve_stuck
    fault_added_delay fault_stuck_fd fault_valve_stuck_default fault_valve_stuck_shipped_default fault_valve_stuck_pressure overrun_burst overrun_cpu_load trip_reset_not_learned state_readonly state_disk_full sigkill_random sigterm sigint clock_jump
    lcm_garbage)
foreach(c ${_fc_cases})
  add_test(NAME pmilcd_fault_${c}
           COMMAND ${PMILC_PYTHON} ${_fc} ${c} $<TARGET_FILE:pmilcd> ${PMILC_LCM_PYTHON_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work/faults $<TARGET_FILE:pmilc_clock_jump_shim>)
  set_tests_properties(pmilcd_fault_${c} PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 LABELS faults
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()
# Timing-bound cases run alone: they should not compete with each other on 2 cores.
set_tests_properties(pmilcd_fault_fault_dropout pmilcd_fault_overrun_burst pmilcd_fault_overrun_cpu_load pmilcd_fault_clock_jump
                     pmilcd_fault_sigkill_random PROPERTIES RUN_SERIAL TRUE)
