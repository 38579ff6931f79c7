// The example of docs/ilc-library.md, compiled and run: the batch library used on its own, with
// a user's model and a user's plant (no daemon, no controller interface, no pmilc types beyond
// the library's). If this file changes, change the doc's copy.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

// --- docs/ilc-library.md example begins ---
#include "pmilc/core/ilc/batch_ilc.hpp"

namespace ilc = pmilc::core::ilc;

// A user's discrete SISO plant, order 3, sampled at 1 ms (x[k+1] = A x + B u, y = C x + D u).
pmilc::core::DiscreteLti make_model() {
  Eigen::MatrixXd A(3, 3);
  A << 0.9, 0.05, 0.0,
       0.0, 0.8, 0.1,
       0.0, 0.0, 0.7;
  Eigen::VectorXd B(3);
  B << 0.0, 0.1, 1.0;
  Eigen::RowVectorXd C(3);
  C << 1.0, 0.5, 0.2;
  return {A, B, C, 0.0, 1e-3};
}

// One trial from rest: y = plant(u), returns e = r − y.
std::vector<double> run_trial(const pmilc::core::DiscreteLti& plant, const std::vector<double>& r,
                              const std::vector<double>& u) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(plant.order());
  std::vector<double> e(r.size());
  for (std::size_t k = 0; k < r.size(); ++k) {
    e[k] = r[k] - (plant.C.dot(x) + plant.D * u[k]);
    x = plant.A * x + plant.B * u[k];
  }
  return e;
}

double learn(int trials) {
  const pmilc::core::DiscreteLti model = make_model();
  pmilc::core::DiscreteLti plant = model;
  plant.A(0, 0) = 0.92;  // the real plant differs from the model
  const std::size_t N = 1000;
  std::vector<double> r(N), u(N, 0.0);
  for (std::size_t k = 0; k < N; ++k) r[k] = std::sin(2.0 * std::numbers::pi * static_cast<double>(k) / N);

  ilc::BatchOptions opt;
  opt.q_taps = ilc::ZeroPhaseQ::gaussian_taps(5.0);  // zero-phase Q, σ = 5 samples
  ilc::BatchNoilc law(model, N, pmilc::core::NoilcWeights{1e-6, 1e-3},
                      ilc::TrialConvention::reset_each_trial, opt);
  std::vector<double> e;
  for (int i = 0; i < trials; ++i) {
    e = run_trial(plant, r, u);
    if (!law.next_input(std::span<const double>(u), e, u)) return NAN;  // u ← u_{i+1}, in place
  }
  e = run_trial(plant, r, u);
  double s = 0.0;
  for (double v : e) s += v * v;
  return std::sqrt(s / static_cast<double>(N));  // RMS error after `trials` updates
}
// --- docs/ilc-library.md example ends ---

// The example learns: the RMS error falls by two orders of magnitude in 10 trials on a plant the
// model gets wrong (the Q filter bounds the final error; without model error it would go lower).
TEST(BatchIlcExample, LearnsOnAMismatchedPlant) {
  const double e0 = learn(0), e10 = learn(10);
  std::printf("RMS error: %.3e before learning, %.3e after 10 trials\n", e0, e10);
  EXPECT_LT(e10, 1e-2 * e0);
}
