# pmilc_persistence: the learning-memory state file (atomic write, validated load).
add_library(pmilc_persistence STATIC state_file.cpp state_dir.cpp)
add_library(pmilc::persistence ALIAS pmilc_persistence)
target_include_directories(pmilc_persistence PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_persistence PUBLIC pmilc_core PRIVATE pmilc_warnings)
