# End-to-end tests of the hardware backend against the rig emulator (issue 5).
# Added from test/unit/hw/CMakeLists.txt (or by test/integration/CMakeLists.txt): only once.
if(TARGET hw_e2e OR NOT TARGET pmilc_hw OR NOT TARGET pmilc_supervisor)
  return()
endif()
add_executable(hw_e2e hw_e2e.cpp)
target_link_libraries(hw_e2e PRIVATE pmilc_hw pmilc_supervisor pmilc_test_support pmilc_warnings)
foreach(scenario clean drop corrupt freeze heartbeat)
  add_test(NAME hw_e2e_unix_${scenario} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_rt.sh $<TARGET_FILE:hw_e2e> ${PMILC_PYTHON} ${scenario})
  set_tests_properties(hw_e2e_unix_${scenario} PROPERTIES TIMEOUT 90 RUN_SERIAL ON
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endforeach()
# Over LCM, multi-process, inside a private network namespace (SKIP where unshare -n is refused).
if(DEFINED PMILC_IO_LCM_PYTHON_DIR)
  foreach(scenario clean heartbeat)
    add_test(NAME hw_e2e_lcm_${scenario}
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_hw_lcm.sh $<TARGET_FILE:hw_e2e> ${PMILC_PYTHON} ${scenario})
    set_tests_properties(hw_e2e_lcm_${scenario} PROPERTIES TIMEOUT 90 RUN_SERIAL ON SKIP_RETURN_CODE 77
      ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python:${PMILC_IO_LCM_PYTHON_DIR};PYTHONDONTWRITEBYTECODE=1")
  endforeach()
endif()
