# Tests of the hardware backend (issue 5).
if(NOT TARGET pmilc_hw)
  return()
endif()
pmilc_add_gtest(test_hw_codec SOURCES test_hw_codec.cpp LIBS pmilc_hw)
target_compile_definitions(test_hw_codec PRIVATE PMILC_CAN_VECTORS="${PROJECT_SOURCE_DIR}/test/vectors/can_frames.json")
pmilc_add_gtest(test_hw_backend SOURCES test_hw_backend.cpp LIBS pmilc_hw pmilc_test_support)
pmilc_add_gtest(test_hw_settings SOURCES test_hw_settings.cpp LIBS pmilc_hw pmilc_config)

# SocketCAN on vcan0, or a ctest SKIP with the reason (this machine's kernel has no AF_CAN).
add_executable(hw_socketcan_vcan0 hw_socketcan_vcan0.cpp)
target_link_libraries(hw_socketcan_vcan0 PRIVATE pmilc_hw pmilc_warnings)
add_test(NAME hw_socketcan_vcan0 COMMAND hw_socketcan_vcan0)
set_tests_properties(hw_socketcan_vcan0 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 10)

# C++ sim plant vs the Python emulator plant: same input sequence → same x1 within 1e-9 m.
if(TARGET pmilc_sim)
  add_executable(hw_sim_trajectory hw_sim_trajectory.cpp)
  target_link_libraries(hw_sim_trajectory PRIVATE pmilc_sim pmilc_warnings)
  add_test(NAME hw_plant_agreement
           COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/plant_agreement.py $<TARGET_FILE:hw_sim_trajectory>)
  set_tests_properties(hw_plant_agreement PROPERTIES TIMEOUT 120
    ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;PYTHONDONTWRITEBYTECODE=1")
endif()

# End-to-end tests live in test/integration/hw; registered from here (the guard there
# makes a second add_subdirectory from test/integration/CMakeLists.txt harmless).
if(EXISTS ${PROJECT_SOURCE_DIR}/test/integration/hw/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/test/integration/hw ${CMAKE_CURRENT_BINARY_DIR}/e2e)
endif()
