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
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_replay.sh ${PMILC_PYTHON} ${PMILC_LCM_PYTHON_DIR} ${_site}/bin
                 $<TARGET_FILE:pmilcd> $<TARGET_FILE:pmilc-replay> ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/python
                 ${CMAKE_CURRENT_BINARY_DIR}/work)
# RUN_SERIAL: pmilcd ticks in real time; the logger must not lose packets to a busy machine.
set_tests_properties(replay_netns_record_verify_report PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
