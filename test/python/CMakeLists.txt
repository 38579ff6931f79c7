# The Python suite (pytest) as one ctest test. PMILC_PYTHON is the venv's python
# (cache variable of the top CMakeLists); PYTHONPATH makes the package importable
# even where the editable install is missing. No cache dir in the source tree. PMILC_SIM: the
# real-run tests of test_compare_laws.py (pmilc-sim of this build).
add_test(NAME python_tests
  COMMAND ${PMILC_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_tests PROPERTIES
  ENVIRONMENT "PYTHONPATH=${PROJECT_SOURCE_DIR}/python;MPLBACKEND=Agg;PYTHONDONTWRITEBYTECODE=1;PMILC_SIM=$<TARGET_FILE:pmilc-sim>"
  TIMEOUT 900  # 300 s timed out under stress-ng --cpu 4 --io 2 --vm 1 beside 6 builds (issue 17): the host's pace
  LABELS python)
