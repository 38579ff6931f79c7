# pmilc_hw: the hardware backend (issue 5): I/O-node frame codec, calibration, transports
# (SocketCAN / AF_UNIX seqpacket CanPort, LCM), HwBackend : hal::Backend, [backend.hw] reader.
add_library(pmilc_hw STATIC io_codec.cpp calibration.cpp can_port.cpp transport.cpp hw_backend.cpp hw_settings.cpp)
add_library(pmilc::hw ALIAS pmilc_hw)
target_include_directories(pmilc_hw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_hw PUBLIC pmilc::core PRIVATE pmilc_config pmilc_warnings)

# The I/O node's messages as LCM types (package pmilc_io), generated like src/telemetry's:
# C++ headers under ${CMAKE_BINARY_DIR}/lcmtypes/cpp/pmilc_io, Python under ${CMAKE_BINARY_DIR}/python/pmilc_io.
if(lcm_FOUND AND TARGET pmilc_runtime)
  find_package(Threads REQUIRED)
  set(io_types pmilc_io_setpoint_t pmilc_io_sensor_t pmilc_io_heartbeat_t)
  set(io_cpp ${CMAKE_BINARY_DIR}/lcmtypes/cpp)
  set(io_py ${CMAKE_BINARY_DIR}/python)
  set(PMILC_IO_LCM_PYTHON_DIR ${io_py} CACHE INTERNAL "Where the generated Python package pmilc_io lives")
  set(io_sources "")
  set(io_outputs "")
  foreach(t IN LISTS io_types)
    list(APPEND io_sources ${CMAKE_CURRENT_SOURCE_DIR}/lcmtypes/${t}.lcm)
    list(APPEND io_outputs ${io_cpp}/pmilc_io/${t}.hpp ${io_py}/pmilc_io/${t}.py)
  endforeach()
  add_custom_command(
    OUTPUT ${io_outputs} ${io_py}/pmilc_io/__init__.py
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${io_cpp}/pmilc_io ${io_py}/pmilc_io
    COMMAND lcm-gen --cpp --cpp-hpath ${io_cpp} --python --ppath ${io_py} ${io_sources}
    DEPENDS ${io_sources} lcm-gen
    COMMENT "lcm-gen: pmilc_io types (C++ and Python)"
    VERBATIM)
  add_custom_target(pmilc_io_lcmtypes_gen DEPENDS ${io_outputs})
  target_sources(pmilc_hw PRIVATE lcm_transport.cpp)
  add_dependencies(pmilc_hw pmilc_io_lcmtypes_gen)
  target_compile_definitions(pmilc_hw PRIVATE PMILC_HW_HAVE_LCM=1)
  target_include_directories(pmilc_hw SYSTEM PRIVATE ${io_cpp} $<TARGET_PROPERTY:lcm,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(pmilc_hw PRIVATE lcm pmilc_runtime Threads::Threads)
else()
  message(STATUS "hw: lcm CMake package not found; the LCM transport is left out")
endif()
