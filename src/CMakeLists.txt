# src: one library per folder; folders appear as colleagues land them.
foreach(d config laws theta identify study runtime persistence telemetry supervisor pipeline daemon hw replay)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
