# pmilc_identify: the identification experiment (issue 15) — the excitation of core/excitation.hpp as a
# law the daemon's loop runs (pmilcd --identify), and the log → fit → [model] path of pmilc-identify.
add_library(pmilc_identify STATIC identification_law.cpp)
add_library(pmilc::identify ALIAS pmilc_identify)
target_include_directories(pmilc_identify PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_identify PUBLIC pmilc::config pmilc::core PRIVATE pmilc_warnings)
