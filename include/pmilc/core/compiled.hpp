// Header-only or compiled configure-time numerics (the spdlog SPDLOG_COMPILED_LIB pattern).
//
// The dense numerics the configure-time limits and the ZOH discretisation use — the matrix
// exponential (Eigen's unsupported MatrixFunctions), the real eigen-solver, complex LU solves — are the
// costliest Eigen code to compile: 10–16 s of every translation unit that includes the loop analysis
// (clang -ftime-trace of src/theta/theta_adapter.cpp: EigenSolver 4.3 s, discretize_zoh<2>/<3> 4.4 s,
// complex PartialPivLU 2 s of 16 s of template instantiation), because an inline function's body
// instantiates its templates in every TU that includes it, used or not.
//   - PMILC_CORE_COMPILED defined (this project's own build tree: the pmilc::core CMake target sets it
//     and links pmilc_core_numerics): numerics.hpp only declares them; src/core_numerics/ compiles them once.
//   - not defined (an installed pmilc::core, or any TU of a user's own): they are inline in the headers,
//     the core stays header-only. One program must not mix the two modes (one definition rule).
// Nothing behind this switch runs per tick.
#pragma once

#if defined(PMILC_CORE_COMPILED)
#define PMILC_CORE_INLINE
#else
#define PMILC_CORE_INLINE inline
#endif
