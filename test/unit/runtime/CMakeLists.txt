# Unit tests of the daemon's non-control parts: runtime, persistence, supervisor, telemetry.
if(TARGET pmilc_runtime)
  pmilc_add_gtest(test_spsc_ring SOURCES test_spsc_ring.cpp LIBS pmilc_runtime pmilc_test_support)
  pmilc_add_gtest(test_latency_histogram SOURCES test_latency_histogram.cpp LIBS pmilc_runtime pmilc_test_support)
  pmilc_add_gtest(test_periodic_clock SOURCES test_periodic_clock.cpp LIBS pmilc_runtime pmilc_test_support)
  pmilc_add_gtest(test_realtime SOURCES test_realtime.cpp LIBS pmilc_runtime)
endif()
if(TARGET pmilc_persistence)
  pmilc_add_gtest(test_state_file SOURCES test_state_file.cpp LIBS pmilc_persistence)
endif()
if(TARGET pmilc_supervisor)
  pmilc_add_gtest(test_supervisor SOURCES test_supervisor.cpp LIBS pmilc_supervisor pmilc_test_support)
endif()
if(TARGET pmilc_telemetry)
  pmilc_add_gtest(test_telemetry SOURCES test_telemetry.cpp LIBS pmilc_telemetry pmilc_test_support)
  pmilc_gcc_vptr_pmf_workaround(test_telemetry.cpp)  # lcm-cpp member subscribe (cmake/PmilcWarnings.cmake)
  # Multi-process LCM test: C++ publisher → Python subscriber, in a private network namespace.
  add_executable(pmilc_telemetry_publish_demo telemetry_publish_demo.cpp)
  target_link_libraries(pmilc_telemetry_publish_demo PRIVATE pmilc_telemetry pmilc_warnings)
  add_test(NAME telemetry_netns_python_subscriber
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_netns_lcm_test.sh
                   $<TARGET_FILE:pmilc_telemetry_publish_demo> ${PMILC_PYTHON}
                   ${CMAKE_CURRENT_SOURCE_DIR}/lcm_subscriber.py ${PMILC_LCM_PYTHON_DIR})
  set_tests_properties(telemetry_netns_python_subscriber PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)
endif()
