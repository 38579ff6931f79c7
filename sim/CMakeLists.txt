# pmilc_sim: the in-process simulated pneumatic muscle and its HAL backend.
add_library(pmilc_sim STATIC
  src/plant.cpp
  src/valve.cpp
  src/sensor.cpp
  src/faults.cpp
  src/feedforward.cpp
  src/sim_backend.cpp)
add_library(pmilc::sim ALIAS pmilc_sim)
target_include_directories(pmilc_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_sim PUBLIC pmilc::core PRIVATE pmilc_warnings)
target_compile_features(pmilc_sim PUBLIC cxx_std_20)
