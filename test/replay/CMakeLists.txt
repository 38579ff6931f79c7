# pmilc-replay and pmilc-report on a real pmilcd recording (sim backend, lcm-logger,
# private network namespace): bit-exact --verify, a flipped sensor value found at its
# tick, what-if with other gains, the report's figures, lcm-logplayer → lcm-logger interop.
if(NOT TARGET pmilc-replay OR NOT TARGET pmilcd)
  message(STATUS "replay tests: skipped (need pmilc-replay and pmilcd)")
  return()
endif()
execute_process(COMMAND ${PMILC_PYTHON} -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
                OUTPUT_VARIABLE _site OUTPUT_STRIP_TRAILING_WHITESPACE)
add_test(NAME replay_netns_record_verify_report
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_replay.sh ${PMILC_PYTHON} replay_cases.py ${PMILC_LCM_PYTHON_DIR}
                 ${_site}/bin $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-replay> ${CMAKE_CURRENT_SOURCE_DIR}
                 ${PROJECT_SOURCE_DIR}/python ${CMAKE_CURRENT_BINARY_DIR}/work)
# A 30 ms sensor dropout under finite-difference and Kalman: --verify bit-exact across the gap (the
# logged sample_sequence/sample_periods), falsified ones found at their tick; an old-version log.
add_test(NAME replay_netns_sensor_gap_verify
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_replay.sh ${PMILC_PYTHON} replay_gap_cases.py ${PMILC_LCM_PYTHON_DIR}
                 ${_site}/bin $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-replay> ${CMAKE_CURRENT_SOURCE_DIR}
                 ${PROJECT_SOURCE_DIR}/python ${CMAKE_CURRENT_BINARY_DIR}/work-gap)
# [controller.theta] (issue 14): θ̂ on PMILC_TRIAL/BUFFERS, --verify bit-exact across θ̂ swaps, resume, box refusal.
add_test(NAME replay_netns_theta
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_replay.sh ${PMILC_PYTHON} replay_theta_cases.py ${PMILC_LCM_PYTHON_DIR}
                 ${_site}/bin $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-replay> ${CMAKE_CURRENT_SOURCE_DIR}
                 ${PROJECT_SOURCE_DIR}/python ${CMAKE_CURRENT_BINARY_DIR}/work-theta)
set(_replay_tests replay_netns_record_verify_report replay_netns_sensor_gap_verify replay_netns_theta)
# The hardware backend against the rig emulator (test/integration/hw, case learngaps: 30/40/50 ms link
# gaps), recorded: --verify bit-exact across the repeats and the ticks that spanned several periods.
if(DEFINED PMILC_IO_LCM_PYTHON_DIR)
  add_test(NAME replay_netns_hw_link_gap_verify
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_replay.sh ${PMILC_PYTHON} replay_hw_gap_cases.py
                   ${PMILC_LCM_PYTHON_DIR} ${_site}/bin $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-replay>
                   ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/python ${CMAKE_CURRENT_BINARY_DIR}/work-hw-gap
                   ${PMILC_PYTHON} ${PROJECT_SOURCE_DIR}/test/integration/hw ${PMILC_IO_LCM_PYTHON_DIR})
  set_tests_properties(replay_netns_hw_link_gap_verify PROPERTIES ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
  list(APPEND _replay_tests replay_netns_hw_link_gap_verify)
endif()
# RUN_SERIAL: pmilcd ticks in real time; the logger must not lose packets to a busy machine.
set_tests_properties(${_replay_tests} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
