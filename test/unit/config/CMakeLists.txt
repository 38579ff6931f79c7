# Unit tests of the strict config reader and the scenario sections; study runner tests
# (determinism, JSON fields, CLI exit codes) when the study is built.
pmilc_add_gtest(test_config SOURCES test_config.cpp LIBS pmilc::config)

if(TARGET pmilc::study)
  pmilc_add_gtest(test_study SOURCES test_study.cpp LIBS pmilc::study)
  target_compile_definitions(test_study PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
  # [model] (issue 15): parsing, errors, and bit-identity of a [model] equal to [plant].
  pmilc_add_gtest(test_model_section SOURCES test_model_section.cpp LIBS pmilc::study)
  target_compile_definitions(test_model_section PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
if(TARGET pmilc-sim)
  # The CLI: a bad flag → exactly one line on stderr and exit 2; a bad config → exit 2;
  # an infeasible scenario without --allow-infeasible → exit 3.
  set(_sim $<TARGET_FILE:pmilc-sim>)
  set(_chk ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.sh)
  add_test(NAME pmilc_sim_cli_bad_flag COMMAND sh ${_chk} 2 1 ${_sim} --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --no-such-flag)
  add_test(NAME pmilc_sim_cli_bad_controller COMMAND sh ${_chk} 2 1 ${_sim} --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --controller foo)
  add_test(NAME pmilc_sim_cli_missing_config COMMAND sh ${_chk} 2 1 ${_sim} --config /nonexistent/x.toml)
  add_test(NAME pmilc_sim_cli_bad_dt COMMAND sh ${_chk} 2 1 ${_sim} --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --dt 0.0003)
  # The range in the message must be readable (CLI::Range printed 1e-7 as "0.000000").
  add_test(NAME pmilc_sim_cli_dt_out_of_range COMMAND sh ${_chk} 2 1 ${_sim} --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --dt 5)
  set_tests_properties(pmilc_sim_cli_dt_out_of_range PROPERTIES
    PASS_REGULAR_EXPRESSION "exit 2, stderr \\(1 lines\\): pmilc-sim: --dt: Value 5 not in range 1e-07 to 1"
    FAIL_REGULAR_EXPRESSION "FAIL:")
  add_test(NAME pmilc_sim_cli_infeasible_refused COMMAND sh ${_chk} 3 1 ${_sim} --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --quiet)
  add_test(NAME pmilc_sim_cli_help COMMAND sh ${_chk} 0 0 ${_sim} --help)
endif()
if(TARGET pmilcd)
  # Issue 15 item 4: pmilcd checks the reference against [model] before the first trial: paper-sim's 0–40 mm
  # at 1 Hz leaves the valve range → exit 2, one line with the reachable range, nothing started.
  add_test(NAME pmilcd_infeasible_refused COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_cli.sh 2 1 $<TARGET_FILE:pmilcd>
           --config ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml --lcm-url memq:// --state-dir ${CMAKE_CURRENT_BINARY_DIR}/no-state)
  set_tests_properties(pmilcd_infeasible_refused PROPERTIES
    PASS_REGULAR_EXPRESSION "exit 2, stderr \\(1 lines\\): pmilcd: the reference is infeasible .*this muscle reaches .* the reference asks"
    FAIL_REGULAR_EXPRESSION "FAIL:")
endif()
