// IterativeLearningControl2.jl's own NOILC test problem through the batch library, from outside
// the daemon: the library's test/runtests.jl runs ilc(prob, OptimizationILC(ρ = 1e-5, λ = 1e-4);
// actual) for its default 5 iterations and publishes norm(sol2.E[end]) = 0.5615131021547797.
//
// What that number is, read from the library's source (src/IterativeLearningControl2.jl):
//   - plant: double mass (Jm = Jl = 1, k = 100, c0 = c1 = c2 = 1) under the PID
//     10(1 + 1/s)(s + 1)/(0.02 s + 1); the "actual" plant has Jl = 1.5; Ts = 0.02 s, ZOH (c2d's
//     default, exp([A B; 0 0]·Ts)). y = Gr r + Gu a: the ILC input a enters at the plant input.
//     scripts/ilc2jl-models.py rebuilds Gr, Gu with python-control into
//     test/vectors/ilc2jl-double-mass.txt.
//   - r = sign(sin t)((|sin t| + 0.01)^0.2 − 0.01^0.2), t = 0:0.02:3π, N = 472 (t[k] = k/50).
//   - every trial is simulated by lsim from zero state (each trial starts at rest): the reset
//     convention. The law uses Tu = hankel_operator(Gu, N), the N × N Toeplitz of Gu's Markov
//     parameters h_0 = D = 0, h_1, …, h_{N−1} (zero diagonal: u[N−1] moves no sample, e[0] is moved
//     by no input), and a' = ((ρ+λ)I + TuᵀTu)⁻¹((λI + TuᵀTu)a + Tuᵀe) — BatchNoilc's
//     TrialConvention::reset_each_trial exactly (N − 1 learned inputs, the last one ×λ/(ρ+λ)).
//   - E[i] = r − y of trial i (i = 1 … 5, a = 0 in trial 1: 4 updates); norm(E[end]) is the 2-norm
//     over all N samples of trial 5 (Julia's norm of a matrix is its Frobenius norm), not an RMS.
//
// Tolerance 1e-9 absolute on the norm, as asked: the models are the same transfer functions in
// other realisations and the law solves the normal equations by a Riccati sweep instead of a
// dense factorisation, so the two agree only to rounding (≈ 1e-15 here; the dense NumPy rerun in
// scripts/ilc2jl-models.py --check gives 0.5615131021547816).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "pmilc/core/ilc/batch_ilc.hpp"

#ifndef PMILC_TEST_VECTORS
#error "PMILC_TEST_VECTORS (the test/vectors directory) must be defined by the build"
#endif

using namespace pmilc::core;
using namespace pmilc::core::ilc;

namespace {

constexpr double kPublishedFinalNorm = 0.5615131021547797;  // IterativeLearningControl2.jl test/runtests.jl

// The models file: 'model NAME n' then A (row major), B, C, D, one line each.
std::map<std::string, DiscreteLti> read_models(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot open " + path + " (make it with scripts/ilc2jl-models.py)");
  std::map<std::string, DiscreteLti> out;
  double Ts = 0.0;
  std::string line;
  auto read_numbers = [&](Eigen::Index count) {
    std::getline(f, line);
    std::istringstream s(line);
    std::vector<double> v;
    double x = 0.0;
    while (s >> x) v.push_back(x);
    if (static_cast<Eigen::Index>(v.size()) != count) throw std::runtime_error("bad line in " + path + ": " + line);
    return v;
  };
  while (std::getline(f, line)) {
    std::istringstream s(line);
    std::string key;
    s >> key;
    if (key == "Ts") s >> Ts;
    if (key != "model") continue;
    std::string name;
    Eigen::Index n = 0;
    s >> name >> n;
    DiscreteLti m;
    const std::vector<double> A = read_numbers(n * n), B = read_numbers(n), C = read_numbers(n), D = read_numbers(1);
    m.A = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(A.data(), n, n);
    m.B = Eigen::Map<const Eigen::VectorXd>(B.data(), n);
    m.C = Eigen::Map<const Eigen::RowVectorXd>(C.data(), n);
    m.D = D[0];
    m.dt_s = Ts;
    out[name] = m;
  }
  return out;
}

std::vector<double> simulate(const DiscreteLti& m, const std::vector<double>& u) {  // lsim from x = 0
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m.order());
  std::vector<double> y(u.size());
  for (std::size_t k = 0; k < u.size(); ++k) {
    y[k] = m.C.dot(x) + m.D * u[k];
    x = m.A * x + m.B * u[k];
  }
  return y;
}

std::vector<double> reference() {
  const std::size_t N = static_cast<std::size_t>(std::floor(3.0 * std::numbers::pi / 0.02)) + 1;  // 0:0.02:3π
  std::vector<double> r(N);
  for (std::size_t k = 0; k < N; ++k) {
    const double s = std::sin(static_cast<double>(k) / 50.0);
    r[k] = (s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0)) * (std::pow(std::abs(s) + 0.01, 0.2) - std::pow(0.01, 0.2));
  }
  return r;
}

double norm(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x * x;
  return std::sqrt(s);
}

// Five trials as ilc(prob, alg; actual) runs them; returns ‖E[i]‖ for i = 1 … 5.
std::vector<double> run(TrialConvention c, const std::map<std::string, DiscreteLti>& models) {
  const std::vector<double> r = reference();
  const std::size_t N = r.size();
  BatchNoilc law(models.at("Gu_model"), N, NoilcWeights{1e-5, 1e-4}, c);
  const std::vector<double> yr = simulate(models.at("Gr_actual"), r);
  std::vector<double> a(N, 0.0), e(N), eps(N), norms;
  for (int trial = 1; trial <= 5; ++trial) {
    const std::vector<double> ya = simulate(models.at("Gu_actual"), a);
    for (std::size_t k = 0; k < N; ++k) e[k] = r[k] - (yr[k] + ya[k]);
    norms.push_back(norm(e));
    if (c == TrialConvention::back_to_back) {
      // As if the trials ran back to back: the next trial's tick-0 error stands in for e[N]; from
      // rest it is e[0] (= 0 here). This is the mapping a user of the daemon's laws had to do.
      const std::vector<double> head{e[0]};
      if (!align_back_to_back(e, head, eps)) throw std::runtime_error("align_back_to_back");
    } else {
      eps = e;
    }
    if (!law.next_input(std::span<const double>(a), eps, a)) throw std::runtime_error("next_input refused");
  }
  return norms;
}

}  // namespace

TEST(BatchIlcIlc2jl, NoilcResetReachesThePublishedFinalErrorNorm) {
  const auto models = read_models(std::string(PMILC_TEST_VECTORS) + "/ilc2jl-double-mass.txt");
  ASSERT_EQ(reference().size(), 472u);
  const std::vector<double> norms = run(TrialConvention::reset_each_trial, models);
  for (std::size_t i = 1; i < norms.size(); ++i) EXPECT_LT(norms[i], norms[i - 1]);  // as the Julia test asserts
  EXPECT_NEAR(norms.back(), kPublishedFinalNorm, 1e-9);
  std::printf("reset_each_trial: ||E[5]|| = %.16g (published %.16g, diff %.2e)\n", norms.back(), kPublishedFinalNorm,
              norms.back() - kPublishedFinalNorm);
}

// The other convention on the same data learns a different (back-to-back) lifted system — the
// last input is learned against the next trial's first error — and misses the published value
// by far more than rounding: the choice is real and must be made explicitly.
TEST(BatchIlcIlc2jl, BackToBackConventionIsADifferentLaw) {
  const auto models = read_models(std::string(PMILC_TEST_VECTORS) + "/ilc2jl-double-mass.txt");
  const std::vector<double> norms = run(TrialConvention::back_to_back, models);
  std::printf("back_to_back: ||E[5]|| = %.16g\n", norms.back());
  EXPECT_GT(std::abs(norms.back() - kPublishedFinalNorm), 1e-6);
}
