# pmilc_theta — the trial-domain θ̂ of "rcilc" (issue 14): the scaled model the laws build from, the
# bounded rate-limited update from core::fit_scales, and the trial observer that records a trial in
# the RT thread and fits/rebuilds off it (a worker in the daemon, inline in the study and replay).
add_library(pmilc_theta STATIC theta.cpp theta_adapter.cpp)
add_library(pmilc::theta ALIAS pmilc_theta)
target_include_directories(pmilc_theta PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_theta PUBLIC pmilc::config pmilc::laws pmilc_pipeline pmilc::core PRIVATE pmilc::identify pmilc_warnings)
