# Benchmarks (issue 8): Google Benchmark binaries + the tick-distribution tool.
# `make bench` runs them all (scripts/run-bench.sh); ctest runs each once briefly
# (keeps them compiling and running; no times are asserted).
if(NOT PMILC_BUILD_BENCH)
  return()
endif()
find_package(benchmark QUIET)
if(NOT benchmark_FOUND OR NOT TARGET pmilc_daemon)
  message(STATUS "pmilc benchmarks: skipped (need Google Benchmark (libbenchmark-dev) and pmilc_daemon)")
  return()
endif()

set(_bench_config ${PROJECT_SOURCE_DIR}/configs/default.toml)
function(pmilc_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE pmilc::daemon pmilc::study benchmark::benchmark pmilc_warnings)
  target_compile_definitions(${name} PRIVATE PMILC_BENCH_CONFIG="${_bench_config}")
endfunction()

pmilc_bench(pmilc_bench_laws bench_laws.cpp)
pmilc_bench(pmilc_bench_sim bench_sim.cpp)
pmilc_bench(pmilc_bench_study bench_study.cpp)
pmilc_bench(pmilc_bench_ticks tick_distribution.cpp)

# CI smoke runs: each binary once, briefly (--benchmark_min_time in seconds, v1.7 syntax).
add_test(NAME bench.laws.smoke COMMAND pmilc_bench_laws --benchmark_min_time=0.001)
add_test(NAME bench.sim.smoke COMMAND pmilc_bench_sim --benchmark_min_time=0.001)
# One study (rcilc, the product law) keeps the smoke run short; make bench runs all five.
add_test(NAME bench.study.smoke COMMAND pmilc_bench_study --benchmark_min_time=0.001 --benchmark_filter=^study20/rcilc/)
add_test(NAME bench.ticks.smoke COMMAND pmilc_bench_ticks --trials 1 --ticks 2000)
set_tests_properties(bench.laws.smoke bench.sim.smoke bench.study.smoke bench.ticks.smoke PROPERTIES LABELS bench TIMEOUT 120)

# The latency tool lives in apps/pmilc-latency; apps/CMakeLists.txt lists its folders
# by name, so until pmilc-latency is in that list it is added from here.
if(NOT TARGET pmilc-latency AND EXISTS ${PROJECT_SOURCE_DIR}/apps/pmilc-latency/CMakeLists.txt)
  add_subdirectory(${PROJECT_SOURCE_DIR}/apps/pmilc-latency ${PROJECT_BINARY_DIR}/apps/pmilc-latency)
endif()

# pmilc-latency: 1 s on memq://, the JSON's contract checked (apps/pmilc-latency/check_latency_json.py).
if(TARGET pmilc-latency)
  add_test(NAME bench.latency.smoke
           COMMAND ${PMILC_PYTHON} ${PROJECT_SOURCE_DIR}/apps/pmilc-latency/check_latency_json.py $<TARGET_FILE:pmilc-latency>
                   ${PROJECT_SOURCE_DIR}/configs/default.toml ${CMAKE_CURRENT_BINARY_DIR}/latency_smoke)
  set_tests_properties(bench.latency.smoke PROPERTIES LABELS bench TIMEOUT 120)
endif()
