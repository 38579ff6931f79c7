# Project-wide warning and sanitizer flags, applied to our own compiled targets
# through pmilc_warnings (never exported to consumers of pmilc::core).
add_library(pmilc_warnings INTERFACE)
target_compile_options(pmilc_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(PMILC_WERROR)
  target_compile_options(pmilc_warnings INTERFACE -Werror)
endif()
if(PMILC_SANITIZE)
  target_compile_options(pmilc_warnings INTERFACE -fsanitize=${PMILC_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(pmilc_warnings INTERFACE -fsanitize=${PMILC_SANITIZE})
endif()

# GCC 12 with -fsanitize=vptr miscompiles a pointer-to-member-function call whose object is read
# through a polymorphic object, e.g. lcm-cpp's LCMMH*Subscription::cb_func
# `(subs->handler->*subs->handlerMethod)(...)`: a bogus "invalid vptr" / "null pointer of type
# LCMMHSubscription" report, and without halt_on_error a wrong `this` (15-line repro without lcm:
# valid C++, clean under clang and under gcc without vptr). Sources that subscribe a member
# function through lcm-cpp list themselves here: vptr off in those files only, the rest of UBSan on.
function(pmilc_gcc_vptr_pmf_workaround)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND PMILC_SANITIZE MATCHES "undefined|vptr")
    set_source_files_properties(${ARGN} DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} PROPERTIES COMPILE_OPTIONS -fno-sanitize=vptr)
  endif()
endfunction()

# pmilc_add_gtest(NAME sources... LIBS libs...)
function(pmilc_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main pmilc_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()
