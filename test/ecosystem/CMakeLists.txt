# The project against the tools its users already use (issue 18): one real pmilcd recording
# (fixture ecosystem_log, made with scripts/lcm-record.sh in a private network namespace) read by
# pmilc-report from a clean environment, lcm-java (the jar of every type), lcm-spy, pmilc-export.
if(NOT TARGET pmilcd OR NOT DEFINED PMILC_LCM_PYTHON_DIR)
  message(STATUS "ecosystem tests: skipped (need pmilcd and the generated LCM types)")
  return()
endif()
execute_process(COMMAND ${PMILC_PYTHON} -c "import sysconfig; print(sysconfig.get_paths()['scripts'])"
                OUTPUT_VARIABLE _venv_bin OUTPUT_STRIP_TRAILING_WHITESPACE)
set(_work ${CMAKE_CURRENT_BINARY_DIR}/work)
set(_log ${_work}/run.lcmlog)
add_test(NAME ecosystem_record_log
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/record_log.sh $<TARGET_FILE:pmilcd> ${PROJECT_SOURCE_DIR} ${_work})
set_tests_properties(ecosystem_record_log PROPERTIES FIXTURES_SETUP ecosystem_log TIMEOUT 60 SKIP_RETURN_CODE 77
  RUN_SERIAL TRUE ENVIRONMENT "PMILC_PYTHON=${PMILC_PYTHON}")

# The venv's lcm-logger is the logger itself (scripts/setup.sh), so a script's `kill $!` stops it (≈ 1 s).
add_test(NAME ecosystem_venv_logger_pid COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/venv_logger_pid.sh ${_venv_bin}
                                                ${CMAKE_CURRENT_BINARY_DIR}/work-logger-pid)
set_tests_properties(ecosystem_venv_logger_pid PROPERTIES TIMEOUT 20)

add_test(NAME ecosystem_report_clean_env
         COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/report_clean_env.py ${_venv_bin} ${_log} ${_work})
set_tests_properties(ecosystem_report_clean_env PROPERTIES FIXTURES_REQUIRED ecosystem_log TIMEOUT 120)

if(DEFINED PMILC_LCM_JAR AND TARGET pmilc_lcm_jar)
  add_test(NAME ecosystem_java_decode_log
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/java_decode.py ${PMILC_JAVAC} ${PMILC_JAVA}
                   ${PMILC_LCM_CORE_JAR} ${PMILC_LCM_JAR} ${_log} ${_work})
  set_tests_properties(ecosystem_java_decode_log PROPERTIES FIXTURES_REQUIRED ecosystem_log TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PMILC_BUILD_DIR=${CMAKE_BINARY_DIR}")
else()
  message(STATUS "ecosystem_java_decode_log: skipped (no JDK: no jar of the LCM types)")
endif()
if(DEFINED PMILC_LCM_JAR AND TARGET pmilc_lcm_jar)
  add_test(NAME ecosystem_lcm_spy_headless
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/spy_headless.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${_log} ${_work})
  set_tests_properties(ecosystem_lcm_spy_headless PROPERTIES FIXTURES_REQUIRED ecosystem_log TIMEOUT 90
    SKIP_RETURN_CODE 77 RUN_SERIAL TRUE ENVIRONMENT "PMILC_PYTHON=${PMILC_PYTHON}")
endif()

add_test(NAME ecosystem_log_stamps COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/log_stamps.py ${_log})
set_tests_properties(ecosystem_log_stamps PROPERTIES FIXTURES_REQUIRED ecosystem_log TIMEOUT 60
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PMILC_BUILD_DIR=${CMAKE_BINARY_DIR}")

add_test(NAME ecosystem_mcap_export
         COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mcap_export.py ${_venv_bin} ${_log} ${_work})
set_tests_properties(ecosystem_mcap_export PROPERTIES FIXTURES_REQUIRED ecosystem_log TIMEOUT 120
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PMILC_BUILD_DIR=${CMAKE_BINARY_DIR}")
