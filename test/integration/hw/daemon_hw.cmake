# pmilcd --backend hw ↔ the rig emulator (issue 5), included from test/integration/CMakeLists.txt
# (pmilcd exists there). Each case runs the real daemon and pmilc-rig inside a private network
# namespace (the daemon's telemetry is read on udpm ttl=0 there); SKIP where unshare -n is refused.
if(NOT DEFINED PMILC_LCM_PYTHON_DIR OR NOT DEFINED PMILC_IO_LCM_PYTHON_DIR)
  message(STATUS "pmilcd hw e2e tests: skipped (generated LCM Python packages not available)")
  return()
endif()
foreach(case unix_learn unix_learngaps unix_freeze unix_heartbeat lcm_learn lcm_learngaps lcm_heartbeat)
  string(REPLACE "_" ";" _parts ${case})
  list(GET _parts 0 _link)
  list(GET _parts 1 _what)
  add_test(NAME pmilcd_hw_${case}
           COMMAND ${CMAKE_CURRENT_LIST_DIR}/run_netns_daemon_hw.sh ${_link} ${_what} $<TARGET_FILE:pmilcd> ${PMILC_PYTHON}
                   ${CMAKE_CURRENT_LIST_DIR}/daemon-hw.toml ${CMAKE_CURRENT_BINARY_DIR}/work/hw_${case})
  # RUN_SERIAL: two 1 kHz processes each with timing bounds; they should not compete with our own tests.
  set_tests_properties(pmilcd_hw_${case} PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_LCM_PYTHON_DIR}:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
# Hardware-path faults through the real processes (issue 7): setpoints rejected by the node, SENSOR
# frames duplicated / reordered, LCM garbage on the node's channels; daemon_hw_faults.py states the
# outcome and tick bound of each. The script enters its own network namespace (SKIP where refused).
foreach(case reject duplicate reorder_burst reorder_long lcm_garbage valve_disable echo_stall node_init seq_skip restart)
  add_test(NAME pmilcd_hw_fault_${case}
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/daemon_hw_faults.py ${case} $<TARGET_FILE:pmilcd> ${PMILC_PYTHON}
                   ${CMAKE_CURRENT_LIST_DIR}/daemon-hw.toml ${CMAKE_CURRENT_BINARY_DIR}/work/hw_fault_${case})
  set_tests_properties(pmilcd_hw_fault_${case} PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_LCM_PYTHON_DIR}:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
# One link syntax (issue 18): pmilcd --link / pmilc-rig --link, bad specs and a 2-trial unix-link run
# (telemetry on memq://: no network, no namespace needed).
foreach(case bad run)
  add_test(NAME pmilcd_link_${case}
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/link_cli_cases.py ${case} $<TARGET_FILE:pmilcd> ${PMILC_PYTHON}
                   ${CMAKE_CURRENT_LIST_DIR}/daemon-hw.toml ${CMAKE_CURRENT_BINARY_DIR}/work/link_${case})
  set_tests_properties(pmilcd_link_${case} PROPERTIES TIMEOUT 60
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endforeach()
set_tests_properties(pmilcd_link_run PROPERTIES RUN_SERIAL TRUE)
# The emulator link (issue 19 item 15): socket path ownership, reconnect after a link loss, exit 5.
foreach(case socket_owner relink sigstop lcm_stall)
  add_test(NAME pmilcd_hw_link_${case}
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/daemon_hw_link.py ${case} $<TARGET_FILE:pmilcd> ${PMILC_PYTHON}
                   ${CMAKE_CURRENT_LIST_DIR}/daemon-hw.toml ${CMAKE_CURRENT_BINARY_DIR}/work/hw_link_${case})
  set_tests_properties(pmilcd_hw_link_${case} PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_LCM_PYTHON_DIR}:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endforeach()
# Issue 15: pmilcd --identify against pmilc-rig (a muscle off from (44)) over the unix CAN link, recorded by
# lcm-logger, then pmilc-identify on the log identifies the emulator's muscle. Outside CI (≈ 40 s of real time
# for the short experiment, ≈ 95 s for the full one, and it does NOT pass yet: docs/results-identify.md):
# configure with -DPMILC_IDENTIFY_E2E=ON, or run scripts/identify-e2e.sh (the full 88 s experiment).
option(PMILC_IDENTIFY_E2E "register the pmilcd --identify ↔ pmilc-rig end-to-end test (long, real time)" OFF)
if(TARGET pmilc-identify AND PMILC_IDENTIFY_E2E)
  add_test(NAME pmilcd_identify_e2e
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/netns-run.sh ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/identify_e2e.py
                   $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-identify> ${PMILC_PYTHON}
                   ${PROJECT_SOURCE_DIR}/configs/rig-hw.toml ${CMAKE_CURRENT_BINARY_DIR}/work/identify_e2e)
  set_tests_properties(pmilcd_identify_e2e PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_LCM_PYTHON_DIR}:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()
