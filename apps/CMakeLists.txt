# apps: one executable per folder; folders appear as colleagues land them.
# apps/common: what every main shares (command-line error handling).
add_library(pmilc_app_common INTERFACE)
target_include_directories(pmilc_app_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common)
foreach(d pmilc-sim pmilcd pmilc-replay pmilc-latency pmilc-sweep)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
