// Dense configure-time numerics behind narrow functions, compiled once or inline (compiled.hpp).
// Configure-time only (allocates): never per tick.
#pragma once

#include <Eigen/Core>
#include <complex>

#include "pmilc/core/compiled.hpp"

namespace pmilc::core::numerics {

// Eigenvalues of a real square matrix (Eigen's EigenSolver: Hessenberg reduction + Francis QR,
// no balancing: balance first where entries span many decades, loop_model.hpp's balanced()).
// false when the QR iteration did not converge (values then unspecified).
PMILC_CORE_INLINE bool eigenvalues(const Eigen::MatrixXd& A, Eigen::VectorXcd& values);

// The same with the eigenvectors (the columns of `vectors`, A·V = V·diag(values)).
PMILC_CORE_INLINE bool eigen_decomposition(const Eigen::MatrixXd& A, Eigen::VectorXcd& values,
                                           Eigen::MatrixXcd& vectors);

// (A⁻¹·b)(0) by LU with partial pivoting (A square, non-singular).
PMILC_CORE_INLINE std::complex<double> first_of_solution(const Eigen::MatrixXcd& A, const Eigen::VectorXcd& b);

// x = A⁻¹·b by LU with partial pivoting, only if the LU's reciprocal condition estimate is ≥ min_rcond;
// false (x untouched) otherwise.
PMILC_CORE_INLINE bool solve_if_conditioned(const Eigen::MatrixXcd& A, const Eigen::VectorXcd& b, double min_rcond,
                                            Eigen::VectorXcd& x);

// exp(M) of a fixed-size square matrix (Eigen MatrixFunctions: scaling and squaring, Padé approximants).
// Compiled for N = 2, 3, 4 (the ZOH of models of order 1–3); header-only: any N.
template <int N>
Eigen::Matrix<double, N, N> matrix_exponential(const Eigen::Matrix<double, N, N>& M);

}  // namespace pmilc::core::numerics

#if defined(PMILC_CORE_COMPILED)
namespace pmilc::core::numerics {
extern template Eigen::Matrix<double, 2, 2> matrix_exponential<2>(const Eigen::Matrix<double, 2, 2>&);
extern template Eigen::Matrix<double, 3, 3> matrix_exponential<3>(const Eigen::Matrix<double, 3, 3>&);
extern template Eigen::Matrix<double, 4, 4> matrix_exponential<4>(const Eigen::Matrix<double, 4, 4>&);
}  // namespace pmilc::core::numerics
#else
#include "pmilc/core/impl/numerics_impl.hpp"
#endif
