# pmilc_supervisor: the safety supervisor between the control law and the valve.
add_library(pmilc_supervisor STATIC supervisor.cpp)
add_library(pmilc::supervisor ALIAS pmilc_supervisor)
target_include_directories(pmilc_supervisor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_supervisor PUBLIC pmilc_core pmilc_runtime PRIVATE pmilc_warnings)
