# pmilc_pipeline: the control tick written once (TickPipeline) and the per-trial metrics (TrialMetrics),
# used by the daemon's ControlLoop, the study runner and pmilc-replay --verify.
add_library(pmilc_pipeline STATIC tick_pipeline.cpp)
add_library(pmilc::pipeline ALIAS pmilc_pipeline)
target_include_directories(pmilc_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_pipeline PUBLIC pmilc_core pmilc_supervisor pmilc_runtime PRIVATE pmilc_warnings)
