# pmilc-replay: the thin main over pmilc::replay (docs/replay.md).
if(NOT TARGET pmilc::replay)
  message(STATUS "pmilc-replay: skipped (pmilc::replay not built)")
  return()
endif()
add_executable(pmilc-replay main.cpp)
target_link_libraries(pmilc-replay PRIVATE pmilc::replay pmilc_app_common pmilc_warnings)
