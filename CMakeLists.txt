cmake_minimum_required(VERSION 3.25)
project(pmilc VERSION 0.1.0 DESCRIPTION "Robust constrained ILC daemon for pneumatic muscles" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(PMILC_WERROR "Treat warnings as errors" OFF)
set(PMILC_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined or thread")
set(PMILC_PYTHON "python3" CACHE FILEPATH "Python interpreter of the project venv")
option(PMILC_BUILD_TESTS "Build the tests" ON)
option(PMILC_BUILD_BENCH "Build the benchmarks" ON)

include(GNUInstallDirs)
include(cmake/PmilcWarnings.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# --- the header-only core: plant models + control laws (Eigen, std only) -----
add_library(pmilc_core INTERFACE)
add_library(pmilc::core ALIAS pmilc_core)
target_include_directories(pmilc_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(pmilc_core INTERFACE Eigen3::Eigen)
target_compile_features(pmilc_core INTERFACE cxx_std_20)
set_target_properties(pmilc_core PROPERTIES EXPORT_NAME core)
# In this build tree the core's dense configure-time numerics (matrix exponential, eigen-solver,
# complex LU: include/pmilc/core/numerics.hpp) are compiled once, in pmilc_core_numerics, instead of
# in every translation unit that includes the loop analysis (include/pmilc/core/compiled.hpp). The
# installed pmilc::core stays header-only: BUILD_INTERFACE only.
add_library(pmilc_core_numerics STATIC src/core_numerics/numerics.cpp)
target_include_directories(pmilc_core_numerics PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(pmilc_core_numerics PUBLIC Eigen3::Eigen PRIVATE pmilc_warnings)
target_compile_definitions(pmilc_core_numerics PUBLIC PMILC_CORE_COMPILED)
target_compile_features(pmilc_core_numerics PUBLIC cxx_std_20)
target_link_libraries(pmilc_core INTERFACE $<BUILD_INTERFACE:pmilc_core_numerics>)

# --- everything that is not the core -----------------------------------------
find_package(tomlplusplus QUIET)
find_package(lcm QUIET)

add_subdirectory(sim)
add_subdirectory(src)
add_subdirectory(apps)

# The jar of every LCM type (pmilc_lcm and pmilc_io) for lcm-spy and lcm-java (scripts/pmilc-spy.sh).
if(lcm_FOUND)
  include(cmake/PmilcLcmJava.cmake)
  file(GLOB _pmilc_lcm_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/telemetry/lcmtypes/*.lcm
       ${CMAKE_CURRENT_SOURCE_DIR}/src/hw/lcmtypes/*.lcm)
  pmilc_lcm_java(pmilc_lcm_jar JAR ${CMAKE_BINARY_DIR}/java/pmilc_lcmtypes.jar LCM_FILES ${_pmilc_lcm_files})
endif()

if(PMILC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(test)
endif()

# --- install + package config so that find_package(pmilc) works ----------------
include(CMakePackageConfigHelpers)
install(DIRECTORY include/pmilc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS pmilc_core EXPORT pmilcTargets)
install(EXPORT pmilcTargets NAMESPACE pmilc:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pmilc)
configure_package_config_file(cmake/pmilcConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pmilcConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pmilc)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pmilcConfigVersion.cmake
  COMPATIBILITY SameMinorVersion ARCH_INDEPENDENT)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pmilcConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/pmilcConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pmilc)
