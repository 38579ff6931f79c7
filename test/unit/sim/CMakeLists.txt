# Unit tests of the simulated plant: one gtest binary per test_*.cpp (add a file, re-run cmake).
file(GLOB sim_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src IN LISTS sim_tests)
  get_filename_component(name ${src} NAME_WE)
  pmilc_add_gtest(sim_${name} SOURCES ${src} LIBS pmilc::sim pmilc_test_support)
endforeach()

# Issue 9's goals on the shipped configs/rig-realistic*.toml (needs the study's factory).
if(TARGET pmilc::study)
  pmilc_add_gtest(sim_rig_goals SOURCES rig_goals.cpp LIBS pmilc::study pmilc::sim)
  target_compile_definitions(sim_rig_goals PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()

# Issue 15's goals: identify random muscles off from (44), then the product law on the identified [model].
if(TARGET pmilc::study AND TARGET pmilc::identify)
  pmilc_add_gtest(sim_identify_goals SOURCES identify_goals.cpp LIBS pmilc::study pmilc::identify pmilc::sim pmilc_test_support)
  target_compile_definitions(sim_identify_goals PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()

# Issue 14's robustness box at 30 trials (corners and edges, apps/pmilc-sweep's run_sweep).
if(TARGET pmilc::study AND TARGET pmilc_sweep)
  pmilc_add_gtest(sim_box_sweep SOURCES box_sweep.cpp LIBS pmilc_sweep pmilc::study pmilc::sim)
  target_compile_definitions(sim_box_sweep PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()

# Issue 14 item 2: the trial-domain θ̂ (src/theta) converging on the single-parameter edges.
if(TARGET pmilc::study AND TARGET pmilc_theta)
  pmilc_add_gtest(sim_theta_convergence SOURCES theta_convergence.cpp LIBS pmilc::study pmilc_theta pmilc::sim)
  target_compile_definitions(sim_theta_convergence PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
if(TARGET pmilc::study AND TARGET pmilc_theta)
  pmilc_add_gtest(sim_theta_swap SOURCES theta_swap.cpp LIBS pmilc::study pmilc_theta pmilc::sim pmilc_test_support)
  target_compile_definitions(sim_theta_swap PRIVATE PMILC_CONFIGS_DIR="${PROJECT_SOURCE_DIR}/configs")
endif()
