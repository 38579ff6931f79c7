# pmilc_hw: the hardware backend (issue 5): I/O-node frame codec, calibration, transports
# (SocketCAN / AF_UNIX seqpacket CanPort, LCM), HwBackend : hal::Backend, [backend.hw] reader.
add_library(pmilc_hw STATIC io_codec.cpp calibration.cpp can_port.cpp can_capture.cpp transport.cpp relink.cpp hw_backend.cpp hw_settings.cpp)
add_library(pmilc::hw ALIAS pmilc_hw)
target_include_directories(pmilc_hw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_hw PUBLIC pmilc::core PRIVATE pmilc_config pmilc_warnings)
# can_capture.cpp: runtime's SpscRing and a writer thread.
find_package(Threads REQUIRED)
target_link_libraries(pmilc_hw PRIVATE pmilc_runtime Threads::Threads)

# The I/O node's messages as LCM types (package pmilc_io), generated like src/telemetry's
# (cmake/PmilcLcmGen.cmake): C++ headers under ${CMAKE_BINARY_DIR}/lcmtypes/cpp/pmilc_io, Python
# under ${CMAKE_BINARY_DIR}/python/pmilc_io.
if(lcm_FOUND AND TARGET pmilc_runtime)
  find_package(Threads REQUIRED)
  include(${PROJECT_SOURCE_DIR}/cmake/PmilcLcmGen.cmake)
  pmilc_lcm_gen(pmilc_io_lcmtypes_gen PACKAGE pmilc_io PYTHON_DIR_VAR PMILC_IO_LCM_PYTHON_DIR
                TYPES pmilc_io_setpoint_t pmilc_io_sensor_t pmilc_io_heartbeat_t)
  target_sources(pmilc_hw PRIVATE lcm_transport.cpp)
  add_dependencies(pmilc_hw pmilc_io_lcmtypes_gen)
  target_compile_definitions(pmilc_hw PRIVATE PMILC_HW_HAVE_LCM=1)
  target_include_directories(pmilc_hw SYSTEM PRIVATE ${PMILC_LCMTYPES_CPP_DIR} $<TARGET_PROPERTY:lcm,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(pmilc_hw PRIVATE lcm pmilc_runtime Threads::Threads)
else()
  message(STATUS "hw: lcm CMake package not found; the LCM transport is left out")
endif()
