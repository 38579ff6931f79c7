# apps: one executable per folder; folders appear as colleagues land them.
foreach(d pmilc-sim pmilcd pmilc-replay pmilc-latency)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
