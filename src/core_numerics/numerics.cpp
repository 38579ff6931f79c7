// The core's dense configure-time numerics, compiled once for the whole project (compiled.hpp):
// PMILC_CORE_COMPILED is defined for this file as for every target linking pmilc::core, so
// numerics.hpp only declares them and the definitions below are emitted here, non-inline.
#include "pmilc/core/impl/numerics_impl.hpp"

namespace pmilc::core::numerics {
template Eigen::Matrix<double, 2, 2> matrix_exponential<2>(const Eigen::Matrix<double, 2, 2>&);
template Eigen::Matrix<double, 3, 3> matrix_exponential<3>(const Eigen::Matrix<double, 3, 3>&);
template Eigen::Matrix<double, 4, 4> matrix_exponential<4>(const Eigen::Matrix<double, 4, 4>&);
}  // namespace pmilc::core::numerics
