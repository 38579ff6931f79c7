# pmilc-sweep: issue 14's robustness box over plant/model mismatches (thin main over sweep.cpp,
# which the ctest box sweep links too).
if(NOT TARGET pmilc::study)
  message(STATUS "pmilc-sweep: skipped (pmilc::study not built)")
  return()
endif()
find_package(Threads REQUIRED)
add_library(pmilc_sweep STATIC sweep.cpp)
target_include_directories(pmilc_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pmilc_sweep PUBLIC pmilc::study Threads::Threads PRIVATE pmilc_warnings)
add_executable(pmilc-sweep main.cpp)
target_link_libraries(pmilc-sweep PRIVATE pmilc_sweep pmilc_app_common pmilc_warnings)
