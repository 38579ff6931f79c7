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

# pmilc_add_gtest(NAME sources... LIBS libs...)
function(pmilc_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main pmilc_warnings)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()
