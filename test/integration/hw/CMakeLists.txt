# End-to-end tests of the hardware backend against the rig emulator (issue 5).
# Added from test/unit/hw/CMakeLists.txt (or by test/integration/CMakeLists.txt): only once.
if(TARGET hw_e2e_unix OR NOT TARGET pmilc_hw OR NOT TARGET pmilc_supervisor)
  return()
endif()
add_executable(hw_e2e_unix hw_e2e_unix.cpp)
target_link_libraries(hw_e2e_unix PRIVATE pmilc_hw pmilc_supervisor pmilc_warnings)
foreach(scenario clean drop corrupt freeze heartbeat)
  add_test(NAME hw_e2e_unix_${scenario} COMMAND hw_e2e_unix ${PMILC_PYTHON} ${scenario})
  set_tests_properties(hw_e2e_unix_${scenario} PROPERTIES TIMEOUT 90 RUN_SERIAL ON
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endforeach()
