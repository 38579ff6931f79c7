# pmilc_lcm_gen(<target> PACKAGE <pkg> TYPES <type>… PYTHON_DIR_VAR <var>)
# One lcm-gen run over ${CMAKE_CURRENT_SOURCE_DIR}/lcmtypes/<type>.lcm (each declaring package <pkg>):
# C++ headers under ${CMAKE_BINARY_DIR}/lcmtypes/cpp/<pkg>, the Python package under
# ${CMAKE_BINARY_DIR}/python/<pkg>; the custom target <target> builds them. The old outputs are
# removed first, so a type dropped from the list leaves no stale file. Sets, in the caller,
# PMILC_LCMTYPES_CPP_DIR (the include root of the headers) and the cache entry <var> (the Python
# root, for PYTHONPATH in tests).
include_guard(GLOBAL)

function(pmilc_lcm_gen target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "PACKAGE;PYTHON_DIR_VAR" "TYPES")
  if(NOT arg_PACKAGE OR NOT arg_TYPES OR NOT arg_PYTHON_DIR_VAR)
    message(FATAL_ERROR "pmilc_lcm_gen(${target}): PACKAGE, TYPES and PYTHON_DIR_VAR are required")
  endif()
  set(cpp ${CMAKE_BINARY_DIR}/lcmtypes/cpp)
  set(py ${CMAKE_BINARY_DIR}/python)
  set(sources "")
  set(outputs "")
  foreach(t IN LISTS arg_TYPES)
    list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/lcmtypes/${t}.lcm)
    list(APPEND outputs ${cpp}/${arg_PACKAGE}/${t}.hpp ${py}/${arg_PACKAGE}/${t}.py)
  endforeach()
  add_custom_command(
    OUTPUT ${outputs} ${py}/${arg_PACKAGE}/__init__.py
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${cpp}/${arg_PACKAGE} ${py}/${arg_PACKAGE}
    COMMAND lcm-gen --cpp --cpp-hpath ${cpp} --python --ppath ${py} ${sources}
    DEPENDS ${sources} lcm-gen
    COMMENT "lcm-gen: ${arg_PACKAGE} types (C++ and Python)"
    VERBATIM)
  add_custom_target(${target} DEPENDS ${outputs})
  set(${arg_PYTHON_DIR_VAR} ${py} CACHE INTERNAL "Where the generated Python package ${arg_PACKAGE} lives")
  set(PMILC_LCMTYPES_CPP_DIR ${cpp} PARENT_SCOPE)
endfunction()
