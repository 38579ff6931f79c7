// SISO LTI models in state-space form: continuous ẋ = A x + B u, y = C x + D u, and discrete
//   x[k+1] = A x[k] + B u[k],  y[k] = C x[k] + D u[k]   (sample period dt [s])
// of compile-time order Nx (the daemon's: fixed sizes, allocation-free per tick) or of run-time
// order (DiscreteLti: the batch ILC library, any order). Types only: the matrix exponential that
// makes a discrete model from a continuous one is in discretize.hpp, which alone pulls in
// Eigen's unsupported MatrixFunctions (slow to compile).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <utility>

namespace pmilc::core {

// Continuous SISO LTI of order Nx (fixed size: the PM's nominal model is order 2).
template <int Nx>
struct ContinuousLti {
  Eigen::Matrix<double, Nx, Nx> A = Eigen::Matrix<double, Nx, Nx>::Zero();
  Eigen::Matrix<double, Nx, 1> B = Eigen::Matrix<double, Nx, 1>::Zero();
  Eigen::Matrix<double, 1, Nx> C = Eigen::Matrix<double, 1, Nx>::Zero();
  double D = 0.0;
};

// Discrete SISO LTI of order Nx sampled at dt_s with ZOH on the input.
template <int Nx>
struct DiscreteStateSpace {
  static constexpr int order = Nx;
  Eigen::Matrix<double, Nx, Nx> A = Eigen::Matrix<double, Nx, Nx>::Identity();
  Eigen::Matrix<double, Nx, 1> B = Eigen::Matrix<double, Nx, 1>::Zero();
  Eigen::Matrix<double, 1, Nx> C = Eigen::Matrix<double, 1, Nx>::Zero();
  double D = 0.0;
  double dt_s = 0.0;  // sample period [s]

  // One tick of the discrete model (allocation-free: fixed sizes).
  [[nodiscard]] Eigen::Matrix<double, Nx, 1> next(const Eigen::Matrix<double, Nx, 1>& x, double u) const noexcept {
    return A * x + B * u;
  }
  [[nodiscard]] double output(const Eigen::Matrix<double, Nx, 1>& x, double u) const noexcept {
    return C.dot(x) + D * u;
  }
};

using DiscreteStateSpace2 = DiscreteStateSpace<2>;

// Discrete SISO LTI of run-time order n = A.rows() (any n ≥ 1; dt_s may be 0 if unknown: the
// lifted laws need only A, B, C, D). Construction-time type: its products allocate.
struct DiscreteLti {
  Eigen::MatrixXd A;      // n × n
  Eigen::VectorXd B;      // n
  Eigen::RowVectorXd C;   // n
  double D = 0.0;
  double dt_s = 0.0;      // sample period [s]

  DiscreteLti() = default;
  DiscreteLti(Eigen::MatrixXd a, Eigen::VectorXd b, Eigen::RowVectorXd c, double d, double dt)
      : A(std::move(a)), B(std::move(b)), C(std::move(c)), D(d), dt_s(dt) {}
  template <int Nx>
  explicit DiscreteLti(const DiscreteStateSpace<Nx>& m) : A(m.A), B(m.B), C(m.C), D(m.D), dt_s(m.dt_s) {}

  [[nodiscard]] Eigen::Index order() const noexcept { return A.rows(); }
  // Same sizes everywhere and n ≥ 1 (callers say what is wrong; this only tells whether).
  [[nodiscard]] bool consistent() const noexcept {
    const Eigen::Index n = A.rows();
    return n >= 1 && A.cols() == n && B.size() == n && C.size() == n;
  }
  [[nodiscard]] bool finite() const noexcept {
    return A.allFinite() && B.allFinite() && C.allFinite() && std::isfinite(D);
  }
};

}  // namespace pmilc::core
