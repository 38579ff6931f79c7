find_package(GTest REQUIRED)
include(GoogleTest)

# Allocation counter shared by every test that proves "allocates nothing".
add_library(pmilc_test_support STATIC unit/test_support/alloc_counter.cpp)
target_include_directories(pmilc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/unit)
target_link_libraries(pmilc_test_support PRIVATE pmilc_warnings)

# Each test folder owns its CMakeLists.txt; folders appear as the parts land.
foreach(dir unit/core unit/sim unit/config unit/runtime unit/hw integration python bench fuzz replay ecosystem)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
