# pmilc_runtime: RT building blocks (SPSC ring, periodic clock, latency histogram, RT setup).
add_library(pmilc_runtime STATIC latency_histogram.cpp periodic_clock.cpp realtime.cpp)
add_library(pmilc::runtime ALIAS pmilc_runtime)
target_include_directories(pmilc_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(Threads REQUIRED)
target_link_libraries(pmilc_runtime PUBLIC pmilc_core Threads::Threads PRIVATE pmilc_warnings)
