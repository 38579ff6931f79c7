# pmilc::laws — the one factory of control laws and velocity estimators (make_controller,
# make_estimator) for pmilc-sim, pmilcd, pmilc-replay and pmilc-latency. Each heavy law in its own
# translation unit (factory_parts.hpp), so they compile in parallel.
add_library(pmilc_laws STATIC factory.cpp factory_sampled_rcilc.cpp factory_lifted.cpp)
add_library(pmilc::laws ALIAS pmilc_laws)
target_include_directories(pmilc_laws PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_laws PUBLIC pmilc::config pmilc::core PRIVATE pmilc_warnings)
