# Security rows of issue 7 through the real pmilcd (security_cases.py; docs/safety.md §1).
# Included from test/integration/CMakeLists.txt, where pmilcd exists. Each case runs in a
# private network namespace and is skipped (77) where the kernel or the box refuses
# the namespace, the privilege drop or the capabilities.
if(NOT DEFINED PMILC_LCM_PYTHON_DIR)
  message(STATUS "security tests: skipped (generated LCM Python package not available)")
  return()
endif()
foreach(c ttl_default commands_off nonroot state_modes state_symlinks service_unit)
  add_test(NAME pmilcd_security_${c}
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/security_cases.py ${c} $<TARGET_FILE:pmilcd>
                   ${PMILC_LCM_PYTHON_DIR} ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work/security)
  set_tests_properties(pmilcd_security_${c} PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 LABELS security
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()
# SCHED_FIFO and a 1 kHz capture: not next to our own timing-bound tests.
set_tests_properties(pmilcd_security_nonroot pmilcd_security_ttl_default PROPERTIES RUN_SERIAL TRUE)
# Issue 19 (a hostile or careless user) and issue 17 item 5: hostile_cases.py, a few seconds each.
foreach(c state_dir_lock state_dir_unusable signals cli_decimal command_flood resume_settings config_cannot_run
          command_auth reset_storm setup_sigterm command_burst)
  add_test(NAME pmilcd_hostile_${c}
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_LIST_DIR}/hostile_cases.py ${c} $<TARGET_FILE:pmilcd>
                   ${PMILC_LCM_PYTHON_DIR} ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work/hostile)
  set_tests_properties(pmilcd_hostile_${c} PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 LABELS security
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endforeach()
