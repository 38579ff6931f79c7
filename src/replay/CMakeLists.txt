# pmilc_replay: reads a pmilcd LCM log (lcm::LogFile), rebuilds the law from the
# recorded config and buffers, verifies it bit for bit or runs a what-if (docs/replay.md).
if(NOT TARGET pmilc::daemon)
  message(STATUS "pmilc_replay: skipped (needs pmilc::daemon)")
  return()
endif()
add_library(pmilc_replay STATIC log_index.cpp verify.cpp what_if.cpp)
add_library(pmilc::replay ALIAS pmilc_replay)
target_include_directories(pmilc_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_replay PUBLIC pmilc::daemon pmilc::study pmilc_telemetry PRIVATE pmilc_warnings)
