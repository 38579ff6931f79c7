# pmilc-sim: offline study runner (thin main over pmilc::study).
if(NOT TARGET pmilc::study)
  message(STATUS "pmilc-sim: skipped (pmilc::study not built)")
  return()
endif()
add_executable(pmilc-sim main.cpp)
target_link_libraries(pmilc-sim PRIVATE pmilc::study pmilc_app_common pmilc_warnings)
target_compile_definitions(pmilc-sim PRIVATE PMILC_PYTHON_DEFAULT="${PMILC_PYTHON}")
