# pmilc::config — strict TOML reader (toml++) and the scenario sections the study owns.
find_package(tomlplusplus REQUIRED)
add_library(pmilc_config STATIC reader.cpp scenario.cpp)
add_library(pmilc::config ALIAS pmilc_config)
target_include_directories(pmilc_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmilc_config PUBLIC pmilc::core PRIVATE tomlplusplus::tomlplusplus pmilc_warnings)
