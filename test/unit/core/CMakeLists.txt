# Unit tests of the header-only core: one gtest binary per test_*.cpp (add a file, re-run cmake).
file(GLOB core_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS core_tests)
  get_filename_component(name ${src} NAME_WE)
  pmilc_add_gtest(${name} SOURCES ${src} LIBS pmilc::core pmilc_test_support)
endforeach()
# Data files of the tests that read them (test/vectors/, written by scripts/).
target_compile_definitions(test_batch_ilc_ilc2jl PRIVATE PMILC_TEST_VECTORS="${PROJECT_SOURCE_DIR}/test/vectors")
# The core as an installed user sees it: header-only, without PMILC_CORE_COMPILED and without
# pmilc_core_numerics (include/pmilc/core/compiled.hpp); so not through pmilc::core.
add_executable(test_core_header_only header_only/test_core_header_only.cpp)
target_include_directories(test_core_header_only PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(test_core_header_only PRIVATE Eigen3::Eigen GTest::gtest_main pmilc_warnings)
gtest_discover_tests(test_core_header_only DISCOVERY_TIMEOUT 60)
