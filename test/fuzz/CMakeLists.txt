# Fuzz targets (issue 7). One source per target defines LLVMFuzzerTestOneInput; it is
#  - PMILC_FUZZ=ON (clang++, scripts/fuzz.sh, build-fuzz/): a libFuzzer binary, run by
#    ctest for PMILC_FUZZ_SECONDS from the checked-in corpus (label "fuzz");
#  - otherwise (the normal g++ build): linked with replay_main.cpp and run by ctest over
#    corpus/<target>/, so every seed and every crash ever found (saved into corpus/)
#    is a regression test of the normal build.
option(PMILC_FUZZ "Build libFuzzer targets (needs clang++ with -fsanitize=fuzzer)" OFF)
# 5 targets × 12 s ≈ 60 s of fuzzing in make test (issue 7's budget).
set(PMILC_FUZZ_SECONDS 12 CACHE STRING "libFuzzer -max_total_time per target in ctest [s]")

set(fuzz_corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
set(fuzz_targets can_codec state_file config)
set(fuzz_libs_can_codec pmilc::hw)
set(fuzz_libs_state_file pmilc::persistence)
set(fuzz_libs_config pmilc::config)
# daemon_config: src/daemon/daemon_config.cpp compiled in (below), not the whole daemon.
if(TARGET pmilc_daemon)
  list(APPEND fuzz_targets daemon_config)
  set(fuzz_libs_daemon_config pmilc::config pmilc::hw pmilc_supervisor pmilc_runtime pmilc::persistence)
endif()
if(TARGET pmilc_lcmtypes AND TARGET pmilc_io_lcmtypes_gen AND TARGET pmilc_daemon)
  list(APPEND fuzz_targets lcm_decode)
  set(fuzz_libs_lcm_decode pmilc_lcmtypes)
endif()

if(PMILC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PMILC_FUZZ=ON needs clang++ (CMAKE_CXX_COMPILER=clang++), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_custom_target(pmilc_fuzz_all)
endif()

foreach(t IN LISTS fuzz_targets)
  if(PMILC_FUZZ)
    set(exe fuzz_${t})
    add_executable(${exe} fuzz_${t}.cpp)
    # -fsanitize=fuzzer links libFuzzer's main; ASan+UBSan make memory errors and UB crash.
    target_compile_options(${exe} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer,address,undefined)
    add_dependencies(pmilc_fuzz_all ${exe})
    # First corpus dir (build tree) receives new inputs; the checked-in one is only read.
    file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/work/${t} ${CMAKE_CURRENT_BINARY_DIR}/artifacts)
    add_test(NAME fuzz.${t}
      COMMAND ${exe} -max_total_time=${PMILC_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048 -print_final_stats=1
              -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${t}-
              ${CMAKE_CURRENT_BINARY_DIR}/work/${t} ${fuzz_corpus}/${t})
    set_tests_properties(fuzz.${t} PROPERTIES LABELS fuzz TIMEOUT 120
      ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1:abort_on_error=1;UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  else()
    set(exe fuzz_replay_${t})
    add_executable(${exe} fuzz_${t}.cpp replay_main.cpp)
    add_test(NAME fuzz_replay.${t} COMMAND ${exe} ${fuzz_corpus}/${t})
    set_tests_properties(fuzz_replay.${t} PROPERTIES LABELS fuzz_replay)
  endif()
  target_link_libraries(${exe} PRIVATE ${fuzz_libs_${t}} pmilc_warnings)
endforeach()

# lcm_decode checks the daemon's own command decoder (src/daemon/command_auth.cpp + hmac_sha256.cpp,
# compiled in directly so that the fuzz build need not build the whole daemon).
foreach(exe fuzz_lcm_decode fuzz_replay_lcm_decode)
  if(TARGET ${exe})
    add_dependencies(${exe} pmilc_lcmtypes_gen pmilc_io_lcmtypes_gen)
    target_sources(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/daemon/command_auth.cpp
                                  ${PROJECT_SOURCE_DIR}/src/daemon/hmac_sha256.cpp)
    # The daemon's full include path (its headers pull in config, hw, runtime, …), without
    # building the daemon library itself.
    target_include_directories(${exe} PRIVATE $<TARGET_PROPERTY:pmilc_daemon,INCLUDE_DIRECTORIES>)
  endif()
endforeach()

foreach(exe fuzz_daemon_config fuzz_replay_daemon_config)
  if(TARGET ${exe})
    target_sources(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/daemon/daemon_config.cpp
                                  ${PROJECT_SOURCE_DIR}/src/daemon/settings_hash.cpp)
    target_include_directories(${exe} PRIVATE ${PROJECT_SOURCE_DIR}/src/daemon/include)
  endif()
endforeach()

# Seed generator (normal build only; not a test): see make_fuzz_seeds.cpp.
if(NOT PMILC_FUZZ AND TARGET pmilc_lcmtypes AND TARGET pmilc_io_lcmtypes_gen)
  add_executable(pmilc_make_fuzz_seeds make_fuzz_seeds.cpp)
  add_dependencies(pmilc_make_fuzz_seeds pmilc_lcmtypes_gen pmilc_io_lcmtypes_gen)
  target_link_libraries(pmilc_make_fuzz_seeds PRIVATE pmilc::hw pmilc::persistence pmilc_lcmtypes pmilc_warnings)
endif()

# Bad-input catalogue of the pmilc-sim binary (docs/safety.md): each bad config or flag
# gives exit 2, exactly one stderr line naming the key, and writes nothing.
if(NOT PMILC_FUZZ AND TARGET pmilc-sim)
  add_test(NAME bad_input.pmilc_sim
    COMMAND ${PMILC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/bad_input/bad_config_cli.py $<TARGET_FILE:pmilc-sim>
            ${PROJECT_SOURCE_DIR}/configs/paper-sim.toml)
  set_tests_properties(bad_input.pmilc_sim PROPERTIES LABELS bad_input TIMEOUT 300)
endif()
