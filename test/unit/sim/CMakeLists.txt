# Unit tests of the simulated plant: one gtest binary per test_*.cpp (add a file, re-run cmake).
file(GLOB sim_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS sim_tests)
  get_filename_component(name ${src} NAME_WE)
  pmilc_add_gtest(sim_${name} SOURCES ${src} LIBS pmilc::sim pmilc_test_support)
endforeach()
