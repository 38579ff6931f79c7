# Unit tests of the header-only core: one gtest binary per test_*.cpp (add a file, re-run cmake).
file(GLOB core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS core_tests)
  get_filename_component(name ${src} NAME_WE)
  pmilc_add_gtest(${name} SOURCES ${src} LIBS pmilc::core pmilc_test_support)
endforeach()
# Data files of the tests that read them (test/vectors/, written by scripts/).
target_compile_definitions(test_batch_ilc_ilc2jl PRIVATE PMILC_TEST_VECTORS="${PROJECT_SOURCE_DIR}/test/vectors")
