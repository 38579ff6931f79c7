# pmilc-identify: the LCM log of `pmilcd --identify` → core::fit_model → [model] block + figure (issue 15).
if(NOT TARGET pmilc::replay)
  message(STATUS "pmilc-identify: skipped (pmilc::replay not built)")
  return()
endif()
add_executable(pmilc-identify main.cpp identify_log.cpp model_report.cpp fit_plot.cpp)
target_link_libraries(pmilc-identify PRIVATE pmilc::replay pmilc::identify pmilc::config pmilc::core pmilc_app_common pmilc_warnings)
