# Unit tests of the header-only core: one gtest binary per test_*.cpp file.
file(GLOB core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/core/test_*.cpp)
foreach(src IN LISTS core_tests)
  get_filename_component(name ${src} NAME_WE)
  pmilc_add_gtest(${name} SOURCES ${src} test_support/alloc_counter.cpp LIBS pmilc::core)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endforeach()
