# apps: one executable per folder; folders appear as colleagues land them.
# apps/common: what every main shares (command-line error handling).
add_library(pmilc_app_common INTERFACE)
target_include_directories(pmilc_app_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/common)
foreach(d pmilc-sim pmilcd pmilc-replay pmilc-latency pmilc-sweep pmilc-identify)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()

# pmilc_run: only what `make run` runs (scripts/run-main.sh): the daemon with its libraries and
# generated LCM types (C++ and Python, through its dependencies), or pmilc-sim where the daemon
# cannot be built (no lcm). `make test` still builds everything.
if(TARGET pmilcd)
  add_custom_target(pmilc_run DEPENDS pmilcd)
else()
  add_custom_target(pmilc_run DEPENDS pmilc-sim)
endif()
