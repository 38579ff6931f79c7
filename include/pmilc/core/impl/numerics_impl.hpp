// Definitions of numerics.hpp: included by numerics.hpp in header-only mode, and by
// src/core_numerics/numerics.cpp (once) in the project's compiled mode (compiled.hpp).
#pragma once

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <unsupported/Eigen/MatrixFunctions>

#include "pmilc/core/numerics.hpp"

namespace pmilc::core::numerics {

PMILC_CORE_INLINE bool eigenvalues(const Eigen::MatrixXd& A, Eigen::VectorXcd& values) {
  const Eigen::EigenSolver<Eigen::MatrixXd> es(A, false);
  if (es.info() != Eigen::Success) return false;
  values = es.eigenvalues();
  return true;
}

PMILC_CORE_INLINE bool eigen_decomposition(const Eigen::MatrixXd& A, Eigen::VectorXcd& values,
                                           Eigen::MatrixXcd& vectors) {
  const Eigen::EigenSolver<Eigen::MatrixXd> es(A, true);
  if (es.info() != Eigen::Success) return false;
  values = es.eigenvalues();
  vectors = es.eigenvectors();
  return true;
}

PMILC_CORE_INLINE std::complex<double> first_of_solution(const Eigen::MatrixXcd& A, const Eigen::VectorXcd& b) {
  return A.partialPivLu().solve(b)(0);
}

PMILC_CORE_INLINE bool solve_if_conditioned(const Eigen::MatrixXcd& A, const Eigen::VectorXcd& b, double min_rcond,
                                            Eigen::VectorXcd& x) {
  const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(A);
  if (!(lu.rcond() >= min_rcond)) return false;
  x = lu.solve(b);
  return true;
}

template <int N>
Eigen::Matrix<double, N, N> matrix_exponential(const Eigen::Matrix<double, N, N>& M) {
  return M.exp();
}

}  // namespace pmilc::core::numerics
