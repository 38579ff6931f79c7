// QFilterRows (coarse grid + cubic interpolation of SampledRcilc's learning row) against the
// plain rows: a rigorous worst-case bound over every error signal |e| ≤ 10 mm, measured
// errors on realistic and hostile signals, determinism under spreading, invalidation when the
// previous-trial column is rewritten, and no allocation per tick.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "test_support/alloc_counter.hpp"
#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/q_filter_rows.hpp"
#include "pmilc/core/rcilc_sampled.hpp"

using namespace pmilc;

namespace {
constexpr double kDt = 1e-3;
constexpr double kBarrier = 0.01;  // kb1 = 10 mm: |z1| ≤ kb1 inside the barrier

// The three combined, reversed kernels of SampledRcilc (QFilterRows::from_gaussian).
struct Kernels {
  std::vector<double> qa, qb, qg;
};
Kernels kernels(double sigma_s, double tau_s) {
  const core::QFilterRows r = core::QFilterRows::from_gaussian(core::GaussianKernels(sigma_s, kDt), tau_s, 2000, 0, 1);
  return {r.kernel_a(), r.kernel_b(), r.kernel_g()};
}
// Plain row: every tap, index wrapped per tap (the definition).
double plain(const std::vector<double>& q, const std::vector<double>& e, long kc) {
  const long N = static_cast<long>(e.size()), W = static_cast<long>(q.size() / 2);
  double s = 0.0;
  for (long t = 0; t < static_cast<long>(q.size()); ++t) s += q[static_cast<std::size_t>(t)] * e[static_cast<std::size_t>((((kc - W + t) % N) + N) % N)];
  return s;
}
// Worst case over |e| ≤ 1 of |interpolated − exact| for one kernel: the ℓ1 norm of the
// difference between the exact kernel and the Lagrange-weighted shifted kernels, max over
// the M offsets inside an interval.
double worst_case_per_unit_e(const std::vector<double>& q, int M) {
  const long L = static_cast<long>(q.size());
  auto at = [&](long t) { return (t >= 0 && t < L) ? q[static_cast<std::size_t>(t)] : 0.0; };
  double worst = 0.0;
  for (int i = 0; i < M; ++i) {
    const double u = static_cast<double>(i) / M;
    const double w[4] = {-u * (u - 1) * (u - 2) / 6, (u + 1) * (u - 1) * (u - 2) / 2, -(u + 1) * u * (u - 2) / 2,
                         (u + 1) * u * (u - 1) / 6};
    double l1 = 0.0;
    for (long d = -3L * M; d < L + 3L * M; ++d) {
      double interp = 0.0;
      for (int j = 0; j < 4; ++j) interp += w[j] * at(d - ((j - 1) * M - i));
      l1 += std::abs(at(d) - interp);
    }
    worst = std::max(worst, l1);
  }
  return worst;
}
// Per-phase coefficients at the nominal point (49 N, P0 = 1.8e5 Pa, inflation branch).
struct Phase {
  double Kbar, Bbar, c;
};
Phase nominal() {
  const core::PhysicalParams p;
  const double P0 = 1.8e5, M = p.mass_kg;
  return {p.spring(P0) / M, p.damping(P0, core::DampingBranch::inflation) / M, 0.0024 / M};
}
}  // namespace

// The error bound, in position-equivalent metres: the row is (K̄A + B̄B + G)/c and K̄·(error
// in A + (B̄/K̄)·error in B + error in G / K̄) is what an equal error in the filtered position
// would give, so ε_x = εA + (B̄/K̄)εB + εG/K̄ is comparable with the sensor's 0.01 mm. Asserted
// ≤ 2.5e-6 m (a quarter of the sensor resolution) for every |e| ≤ kb1 at σ = 50 ms, M = ⌊σ/10⌋
// = 5 ticks, with and without a 20 ms valve-lag compensation (τ̂ amplifies the 3rd derivative).
// The bound scales as M⁴ (cubic interpolation): M = 4 gives ≈ 7.7e-7 m, M = 6 ≈ 3.9e-6 m.
TEST(QFilterRows, WorstCaseErrorOverEveryBoundedErrorIsFarBelowTheSensorResolution) {
  const Phase ph = nominal();
  for (double tau : {0.0, 0.02}) {
    const Kernels k = kernels(0.05, tau);
    const int M = core::QFilterRows::grid_step_for(0.05 / kDt);
    EXPECT_EQ(M, 5);
    const double eA = kBarrier * worst_case_per_unit_e(k.qa, M);
    const double eB = kBarrier * worst_case_per_unit_e(k.qb, M);
    const double eG = kBarrier * worst_case_per_unit_e(k.qg, M);
    const double ex = eA + ph.Bbar / ph.Kbar * eB + eG / ph.Kbar;
    std::printf("[measure] sigma 50 ms, tau %.3f s, M = %d: worst case over |e| <= 10 mm: A %.3e m, B %.3e m/s, "
                "G %.3e m/s^2 -> %.3e m position-equivalent\n", tau, M, eA, eB, eG, ex);
    EXPECT_LT(ex, 2.5e-6);
  }
}

// Measured against the plain rows for every phase of three trials: a smooth error (what
// learning leaves), a sensor-quantised random one, and a ±kb1 square wave with a jump at the
// wrap (the hardest shape inside the barrier). Tolerance: the worst-case bound above, 2.5e-6 m;
// the smooth error must also stay below 1e-7 m (1 % of the sensor resolution).
TEST(QFilterRows, EqualsThePlainRowsWithinTheBoundOnEveryPhase) {
  const std::size_t N = 2000;
  const Phase ph = nominal();
  const Kernels k = kernels(0.05, 0.02);
  const int M = core::QFilterRows::grid_step_for(50.0);
  ASSERT_EQ(M, 5);
  for (int lead : {0, 7, -3}) {
    core::QFilterRows rows(k.qa, k.qb, k.qg, N, lead, M);
    std::vector<std::vector<double>> trials(3, std::vector<double>(N));
    std::uint64_t lcg = 12345;
    for (std::size_t i = 0; i < N; ++i) {
      const double t = static_cast<double>(i) * kDt;
      trials[0][i] = 0.002 * std::sin(2 * std::numbers::pi * t) + 0.0005 * std::sin(2 * std::numbers::pi * 7 * t);
      lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
      trials[1][i] = 1e-5 * std::round(static_cast<double>(lcg >> 40) / (1 << 24) * 200.0 - 100.0);  // ±1 mm, 0.01 mm steps
      trials[2][i] = ((i / 250) % 2 ? 1.0 : -1.0) * kBarrier;
    }
    for (std::size_t c = 0; c < trials.size(); ++c) {
      const std::vector<double>& e = trials[c];
      double worst = 0.0, scale = 0.0;
      for (std::size_t kk = 0; kk < N; ++kk) {
        const long kc = static_cast<long>(kk) + lead;
        const double ref = (ph.Kbar * plain(k.qa, e, kc) + ph.Bbar * plain(k.qb, e, kc) + plain(k.qg, e, kc)) / ph.c;
        const double got = rows.evaluate(kk, e.data(), ph.Kbar, ph.Bbar, 1.0 / ph.c);
        worst = std::max(worst, std::abs(got - ref));
        scale = std::max(scale, std::abs(ref));
      }
      // Position-equivalent of the worst error: Δr·c/K̄ [m].
      const double ex = worst * ph.c / ph.Kbar;
      std::printf("[measure] lead %d, signal %zu: max|Δr| = %.3e Pa (%.1e of max|r| = %.3e Pa) = %.3e m "
                  "position-equivalent\n", lead, c, worst, worst / scale, scale, ex);
      EXPECT_LT(ex, 2.5e-6);
      if (c == 0) {
        EXPECT_LT(ex, 1e-7);
      }
    }
  }
}

// Spread or not, in order or not: the same grid values (each grid point's taps are summed in
// one fixed order), so any k sequence gives the same bits as the in-order pass.
TEST(QFilterRows, OutOfOrderPhasesGiveTheSameBitsAsTheInOrderPass) {
  const std::size_t N = 1000;
  const Kernels k = kernels(0.05, 0.0);
  std::vector<double> e(N);
  for (std::size_t i = 0; i < N; ++i) e[i] = 0.003 * std::sin(0.01 * static_cast<double>(i * i % 977));
  core::QFilterRows a(k.qa, k.qb, k.qg, N, 0, 6), b(k.qa, k.qb, k.qg, N, 0, 6);
  std::vector<double> in_order(N);
  for (std::size_t kk = 0; kk < N; ++kk) in_order[kk] = a.evaluate(kk, e.data(), 1000.0, 500.0, 2.0);
  for (std::size_t kk : {500u, 3u, 999u, 0u, 1u, 2u, 501u, 777u})
    EXPECT_EQ(b.evaluate(kk, e.data(), 1000.0, 500.0, 2.0), in_order[kk]) << "k = " << kk;
}

// A restore rewrites the previous-trial column. A new trial (k back to 0) invalidates by
// itself; mid-trial, invalidate() is the contract — without it the cached grid is stale.
TEST(QFilterRows, RewrittenColumnIsSeenAfterANewTrialOrInvalidate) {
  const std::size_t N = 1000;
  const Kernels k = kernels(0.05, 0.0);
  std::vector<double> e1(N, 0.001), e2(N, -0.002);
  core::QFilterRows rows(k.qa, k.qb, k.qg, N, 0, 6), fresh1(k.qa, k.qb, k.qg, N, 0, 6),
      fresh2(k.qa, k.qb, k.qg, N, 0, 6);
  for (std::size_t kk = 0; kk < 100; ++kk) (void)rows.evaluate(kk, e1.data(), 1.0, 0.0, 1.0);
  const double stale = rows.evaluate(100, e2.data(), 1.0, 0.0, 1.0);
  EXPECT_EQ(stale, fresh1.evaluate(100, e1.data(), 1.0, 0.0, 1.0))
      << "premise: a mid-trial rewrite is not seen without invalidate()";
  rows.invalidate();
  EXPECT_EQ(rows.evaluate(101, e2.data(), 1.0, 0.0, 1.0), fresh2.evaluate(101, e2.data(), 1.0, 0.0, 1.0));
  EXPECT_NEAR(rows.evaluate(102, e2.data(), 1.0, 0.0, 1.0), -0.002, 1e-6);  // Σh0 = 1; Σh2 ≈ −3e-5 (sampling)
  EXPECT_EQ(rows.evaluate(0, e2.data(), 1.0, 0.0, 1.0), fresh2.evaluate(0, e2.data(), 1.0, 0.0, 1.0));
}

TEST(QFilterRows, NoAllocationPerTick) {
  const std::size_t N = 2000;
  const Kernels k = kernels(0.05, 0.02);
  std::vector<double> e(N, 0.001);
  core::QFilterRows rows(k.qa, k.qb, k.qg, N, 0, 6);
  double s = 0.0;
  test::AllocationScope scope;
  for (int trial = 0; trial < 2; ++trial)
    for (std::size_t kk = 0; kk < N; ++kk) s += rows.evaluate(kk, e.data(), 1.0, 1.0, 1.0);
  rows.invalidate();
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(s));
}

TEST(QFilterRows, BadShapesAreRefused) {
  const Kernels k = kernels(0.05, 0.0);
  EXPECT_THROW(core::QFilterRows(k.qa, k.qb, k.qg, 100, 0, 6), std::invalid_argument);  // N < 2W+1
  EXPECT_THROW(core::QFilterRows(k.qa, k.qb, k.qg, 2000, 0, 0), std::invalid_argument);
  EXPECT_THROW(core::QFilterRows({1.0, 2.0}, {1.0, 2.0}, {1.0, 2.0}, 2000, 0, 1), std::invalid_argument);
}

// The symmetric path of from_gaussian (Σh0·S, Σh1·D, Σh2·S, Σh3·D over the W lags) against the
// generic 3 × (2W+1)-tap sums (exact_sums) at every grid point k = m·M, where the cubic weights are
// (0, 1, 0, 0) and the row is the grid value itself: τ̂ = 0 and 10 ms, lead 0 and 7 (grid points next
// to both trial ends, where one side of the window wraps). The two differ only by the association of
// the same products: tolerance 1e-12 × Σ|q|·|e| (the sums' ℓ1 size; measured ≲ 1e-15 of it).
TEST(QFilterRows, SymmetricGridValuesEqualTheFullTapSums) {
  const std::size_t N = 2000;
  std::vector<double> e(N);
  for (std::size_t i = 0; i < N; ++i)  // a smooth part and a hostile ±1 mm sawtooth
    e[i] = 3e-3 * std::sin(0.0123 * static_cast<double>(i)) + 1e-3 * ((i * 7919u) % 13u == 0 ? 1.0 : -0.3);
  for (const double tau : {0.0, 0.01}) {
    for (const int lead : {0, 7}) {
      core::QFilterRows ra = core::QFilterRows::from_gaussian(core::GaussianKernels(0.05, kDt), tau, N, lead, 5);
      core::QFilterRows rb = ra, rg = ra;
      const Kernels q = kernels(0.05, tau);
      double l1 = 0.0;
      for (std::size_t t = 0; t < q.qa.size(); ++t)
        l1 = std::max({l1, std::abs(q.qa[t]), std::abs(q.qb[t]), std::abs(q.qg[t])});
      l1 *= static_cast<double>(q.qa.size()) * 4e-3;  // ≥ Σ|q|·|e|, |e| ≤ 4 mm
      std::size_t checked = 0;
      for (std::size_t k = 0; k < N; ++k) {
        // evaluate returns K̄·A + B̄·B + G (× 1/c = 1): (1, 0), (0, 1), (0, 0) give A + G, B + G, G
        const double G = rg.evaluate(k, e.data(), 0.0, 0.0, 1.0), A = ra.evaluate(k, e.data(), 1.0, 0.0, 1.0) - G,
                     B = rb.evaluate(k, e.data(), 0.0, 1.0, 1.0) - G;
        if (k % 5 != 0) continue;
        const std::array<double, 3> x = ra.exact_sums(static_cast<std::ptrdiff_t>(k) + lead, e.data());
        ASSERT_NEAR(A, x[0], 1e-12 * l1) << "k " << k << " tau " << tau << " lead " << lead;
        ASSERT_NEAR(B, x[1], 1e-12 * l1) << "k " << k;
        ASSERT_NEAR(G, x[2], 1e-12 * l1) << "k " << k;
        ++checked;
      }
      EXPECT_EQ(checked, N / 5);
    }
  }
}
