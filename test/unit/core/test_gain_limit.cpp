// Sampled-loop gain limit (gain_limit.hpp): against a closed-form Jury test and against an
// independent simulation of the continuous plant with valve lag, delay and estimator.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <initializer_list>
#include <vector>

#include "pmilc/core/estimator.hpp"
#include "pmilc/core/discretize.hpp"
#include "pmilc/core/gain_limit.hpp"
#include "pmilc/core/learning_limit.hpp"

namespace pc = pmilc::core;

namespace {

pc::LoopPlant high_branch() {  // (3) at P0 = 1.8e5 Pa, inflation, 49 N: c = 2.93e-4, K̄ = 1265, B̄ = 561
  const pc::PhysicalParams p;
  return pc::local_plant(p, p.equilibrium_contraction(1.8e5), 0.0, 1.8e5, pc::DampingBranch::inflation);
}
pc::LoopPlant low_branch() {  // low-K branch of (44), the descending half of the 0–30 mm reference
  const pc::PhysicalParams p;
  return pc::local_plant(p, 0.067, 0.0, 1.6e5, pc::DampingBranch::deflation);
}

// Independent check: the continuous plant integrated by RK4 (50 substeps per tick, lag as a
// state), the sensor delay line, the estimator and u = −kv(x̂2 + r x̂1), from a 1 mm offset.
// Returns max |x1| over the last 500 of 6000 ticks [m].
double simulate(const pc::LoopPlant& pl, const pc::LoopTiming& t, const pc::LoopEstimator& est, double kv, double r) {
  double x1 = 1e-3, x2 = 0.0, Pa = 0.0, u_prev = 0.0;
  double ydel[8] = {x1, x1, x1, x1, x1, x1, x1, x1};
  double fd_prev = x1, fd_v = 0.0;
  Eigen::Vector2d xk(x1, 0.0);
  double tail = 0.0;
  const int S = 50;
  const double h = t.dt_s / S;
  for (int k = 0; k < 6000; ++k) {
    const double y = t.sensor_delay_ticks == 0 ? x1 : ydel[t.sensor_delay_ticks - 1];
    double xh1 = x1, xh2 = x2;
    if (est.kind == pc::LoopEstimatorKind::filtered_difference) {
      fd_v += est.fd_alpha * ((y - fd_prev) / t.dt_s - fd_v);
      fd_prev = y;
      xh1 = y;
      xh2 = fd_v;
    } else if (est.kind == pc::LoopEstimatorKind::kalman) {
      const Eigen::Vector2d prior = est.A * xk + est.B * u_prev;
      xk = prior + est.K * (y - prior(0));
      xh1 = xk(0);
      xh2 = xk(1);
    }
    const double u = -kv * (xh2 + r * xh1);
    for (int m = 7; m > 0; --m) ydel[m] = ydel[m - 1];
    ydel[0] = x1;
    auto f = [&](double a, double b, double P, double& da, double& db, double& dP) {
      da = b;
      db = -pl.Kbar * a - pl.Bbar * b + pl.c * (t.valve_lag_s > 0 ? P : u);
      dP = t.valve_lag_s > 0 ? (u - P) / t.valve_lag_s : 0.0;
    };
    for (int s = 0; s < S; ++s) {
      double a1, b1, p1, a2, b2, p2, a3, b3, p3, a4, b4, p4;
      f(x1, x2, Pa, a1, b1, p1);
      f(x1 + h / 2 * a1, x2 + h / 2 * b1, Pa + h / 2 * p1, a2, b2, p2);
      f(x1 + h / 2 * a2, x2 + h / 2 * b2, Pa + h / 2 * p2, a3, b3, p3);
      f(x1 + h * a3, x2 + h * b3, Pa + h * p3, a4, b4, p4);
      x1 += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      x2 += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
      Pa += h / 6 * (p1 + 2 * p2 + 2 * p3 + p4);
    }
    u_prev = u;
    if (!std::isfinite(x1)) return INFINITY;
    if (k >= 5500) tail = std::max(tail, std::abs(x1));
  }
  return tail;
}

}  // namespace

// Plant-state feedback, no lag, no delay: Φ = Ad − Bd·[r, 1]·kv is 2×2, its characteristic
// polynomial z² + a1 z + a0 has a1 = −tr Φ, a0 = det Φ, both affine in kv. Jury: stable iff
// |a0| < 1, 1 + a1 + a0 > 0, 1 − a1 + a0 > 0; the limit is the smallest kv > 0 where one of
// them becomes an equality — solved here in closed form.
TEST(GainLimit, MatchesJuryClosedFormForTheSecondOrderLoop) {
  for (const pc::LoopPlant pl : {high_branch(), low_branch()}) {
    for (const double r : {0.0, 3.0, 100.0}) {
      pc::ContinuousLti<2> c;
      c.A << 0.0, 1.0, -pl.Kbar, -pl.Bbar;
      c.B << 0.0, pl.c;
      const auto d = pc::discretize_zoh(c, 1e-3);
      const Eigen::RowVector2d F(r, 1.0);
      auto coeffs = [&](double kv, double& a1, double& a0) {
        const Eigen::Matrix2d P = d.A - d.B * F * kv;
        a1 = -P.trace();
        a0 = P.determinant();
      };
      double a1_0, a0_0, a1_1, a0_1;
      coeffs(0.0, a1_0, a0_0);
      coeffs(1.0, a1_1, a0_1);
      const double s1 = a1_1 - a1_0, s0 = a0_1 - a0_0;  // slopes in kv
      double lim = INFINITY;
      auto cand = [&](double num, double den) { if (den != 0.0 && num / den > 0.0) lim = std::min(lim, num / den); };
      cand(1.0 - a0_0, s0);             // a0 = 1
      cand(-1.0 - a0_0, s0);            // a0 = −1
      cand(-(1.0 + a1_0 + a0_0), s1 + s0);  // 1 + a1 + a0 = 0
      cand(-(1.0 - a1_0 + a0_0), s0 - s1);  // 1 − a1 + a0 = 0
      const pc::GainLimit g = pc::velocity_gain_limit(pl, {1e-3, 0.0, 0}, pc::LoopEstimator{}, r);
      // Bisection to 1e-6 relative; the eigen-solver's radius is exact to ~1e-12 near 1.
      EXPECT_NEAR(g.kv_max, lim, 2e-6 * lim) << "c = " << pl.c << ", r = " << r;
    }
  }
}

// Issue 3's fact: at a 1 ms tick, plant-state velocity feedback on (3) at P0 goes unstable at
// about 7e6 Pa/(m/s); the Jury value above makes that precise, here only the order is checked.
TEST(GainLimit, ReproducesTheIssueFactsOrderOfMagnitude) {
  const double hi = pc::velocity_gain_limit(high_branch(), {1e-3, 0.0, 0}, pc::LoopEstimator{}, 0.0).kv_max;
  EXPECT_GT(hi, 6e6);
  EXPECT_LT(hi, 8e6);
  // The low-K branch has a ~9–11× larger input gain: its limit is that much lower.
  const double lo = pc::velocity_gain_limit(low_branch(), {1e-3, 0.0, 0}, pc::LoopEstimator{}, 0.0).kv_max;
  EXPECT_GT(hi / lo, 8.0);
  EXPECT_LT(hi / lo, 13.0);
}

// Just below the limit the independent simulation decays; just above it grows. At ±10 % the
// spectral radius is ~1e-4…1e-2 away from 1; over 6000 ticks that means decay below the 1 mm
// start vs growth past twice it (the Kalman/low-branch case crosses with a slow real mode, so
// its growth is the slowest: ≈ 2.6× in 6000 ticks).
TEST(GainLimit, BelowStableAboveUnstableInAnIndependentSimulation) {
  const pc::PhysicalParams p;
  const auto nominal = pc::nominal_discrete_model(p, 1.8e5, pc::DampingBranch::inflation, 1e-3);
  const pc::SteadyStateKalman kf(nominal, pc::KalmanNoise{4.0, 2.1e-5 * 2.1e-5});
  pc::LoopEstimator kal;
  kal.kind = pc::LoopEstimatorKind::kalman;
  kal.A = nominal.A;
  kal.B = nominal.B;
  kal.K = kf.gain();
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(1e-3, 20.0).alpha();
  struct Case { pc::LoopPlant pl; pc::LoopTiming t; pc::LoopEstimator e; double r; };
  const Case cases[] = {{high_branch(), {1e-3, 0.01, 1}, fd, 3.0},
                        {low_branch(), {1e-3, 0.01, 1}, fd, 3.0},
                        {low_branch(), {1e-3, 0.01, 1}, kal, 0.0},
                        {high_branch(), {1e-3, 0.0, 0}, pc::LoopEstimator{}, 0.0}};
  for (const Case& c : cases) {
    const pc::GainLimit g = pc::velocity_gain_limit(c.pl, c.t, c.e, c.r);
    ASSERT_TRUE(g.bounded);
    EXPECT_LT(simulate(c.pl, c.t, c.e, 0.9 * g.kv_max, c.r), 1e-3) << "kv* = " << g.kv_max;
    EXPECT_GT(simulate(c.pl, c.t, c.e, 1.1 * g.kv_max, c.r), 2e-3) << "kv* = " << g.kv_max;
  }
}

TEST(GainLimit, RefusesBadInputWithOneLine) {
  EXPECT_THROW((void)pc::velocity_gain_limit({1265, 561, 0.0}, {1e-3, 0.0, 0}, {}, 0.0), std::invalid_argument);
  EXPECT_THROW((void)pc::velocity_gain_limit({1265, 561, 2.9e-4}, {0.0, 0.0, 0}, {}, 0.0), std::invalid_argument);
  EXPECT_THROW((void)pc::velocity_gain_limit({1265, 561, 2.9e-4}, {1e-3, 0.0, -1}, {}, 0.0), std::invalid_argument);
}

// learning_convergence (the frozen-phase learning check): exact at DC, where the ZOH loop without
// feedback has T(1) = c/K̄ and Ĝ⁻¹(0) = K̄/ĉ, so the factor is 1 − γ·c/ĉ (1e-6: the check evaluates
// ω = 1e-6 rad/s, where the phase is ~1e-9); γ* ≈ 2 for a matched model (ρ ≈ 1, φ ≈ ω·dt/2 over
// the band Q passes: 2cos φ/(Qρ) ≥ 2·cos(0.05) at ω ≤ 100 rad/s); and on the rig's loop (FD
// estimator, 10 ms lag, 1 tick, κ2 = 8) γ* stays near 2 on both branches, so γ = 0.3 has a ~6×
// margin (computed: φ ≈ −ω·dt/2, the ZOH's half tick, ρ within 2 % of 1 up to 300 rad/s); a Q of
// σ = 1 ms passes ω ≈ 3000 rad/s, where that half tick turns φ past −90°, and γ* collapses.
TEST(GainLimit, LearningCheckExactAtDcAndNearTwoForAMatchedModel) {
  const pc::LoopPlant hb = high_branch(), lb = low_branch();
  const pc::LoopTiming bare{1e-3, 0.0, 0};
  const pc::LoopEstimator ps;  // plant state
  for (const double c_ratio : {1.0, 2.0}) {
    const pc::LearningCheck c = pc::learning_convergence(hb, bare, ps, 0.0, 0.0, hb, 0.0, c_ratio * hb.c, 0.3, 0.05);
    EXPECT_NEAR(c.dc_factor, 1.0 - 0.3 / c_ratio, 1e-6);
    EXPECT_LE(c.worst_factor, 1.0 + 1e-12);
    EXPECT_NEAR(c.gamma_max, 2.0 * c_ratio, 0.1 * c_ratio);
  }
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(1e-3, 20.0).alpha();
  const pc::LoopTiming rig{1e-3, 0.01, 1};
  for (const pc::LoopPlant& pl : {hb, lb}) {
    const pc::LearningCheck c = pc::learning_convergence(pl, rig, fd, 8.0 / pl.c, 3.0, pl, 0.01, pl.c, 0.3, 0.05);
    EXPECT_GT(c.gamma_max, 1.8);
    EXPECT_LT(c.gamma_max, 2.3);
    EXPECT_LE(c.worst_factor, 1.0 + 1e-12);
    EXPECT_NEAR(c.dc_factor, 0.7, 0.02);  // S(0) = 1/(1 + κ2κ1/K̄) ≈ 0.98 on the high branch
    const pc::LearningCheck narrow = pc::learning_convergence(pl, rig, fd, 8.0 / pl.c, 3.0, pl, 0.01, pl.c, 0.3, 0.001);
    EXPECT_LT(narrow.gamma_max, 0.5 * c.gamma_max);
  }
}

namespace {
struct LoopCase {
  pc::LoopPlant pl;
  pc::LoopTiming t;
  pc::LoopEstimator e;
  double r;
};
// Both branches × {plant state, FD at 20 Hz, Kalman} × {no lag, 10 ms lag} × {0, 1, 3 ticks delay} × r ∈ {0, 3}.
std::vector<LoopCase> loop_cases() {
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(1e-3, 20.0).alpha();
  const pc::PhysicalParams p;
  const auto m = pc::nominal_discrete_model(p, 1.8e5, pc::DampingBranch::inflation, 1e-3);
  pc::LoopEstimator kf;
  kf.kind = pc::LoopEstimatorKind::kalman;
  kf.A = m.A;
  kf.B = m.B;
  kf.K = pc::SteadyStateKalman(m, pc::KalmanNoise{}).gain();
  std::vector<LoopCase> cases;
  for (const pc::LoopPlant& pl : {high_branch(), low_branch()})
    for (const pc::LoopEstimator& e : {pc::LoopEstimator{}, fd, kf})
      for (const double lag : {0.0, 0.01})
        for (const int d : {0, 1, 3})
          for (const double r : {0.0, 3.0}) cases.push_back({pl, {1e-3, lag, d}, e, r});
  return cases;
}
}  // namespace

// The Schur–Cohn search (velocity_gain_limit) against the eigenvalue search it replaced, on 72
// loops: the same first crossing within the bisection bracket (rel_tol = 1e-6: both stop inside a
// bracket that wide around the same ρ = 1 crossing), and conservative: ρ(Φ(kv*)) < 1 by eigenvalues.
TEST(GainLimit, SchurCohnSearchEqualsTheEigenvalueSearch) {
  for (const LoopCase& c : loop_cases()) {
    const pc::GainLimit fast = pc::velocity_gain_limit(c.pl, c.t, c.e, c.r);
    const pc::GainLimit ref = pc::velocity_gain_limit_by_eigenvalues(c.pl, c.t, c.e, c.r);
    ASSERT_TRUE(fast.bounded && ref.bounded);
    ASSERT_NEAR(fast.kv_max, ref.kv_max, 1e-6 * ref.kv_max) << "lag " << c.t.valve_lag_s << " d " << c.t.sensor_delay_ticks;
    ASSERT_LT(pc::spectral_radius(pc::closed_loop_matrix(c.pl, c.t, c.e, fast.kv_max, c.r)), 1.0);
    ASSERT_GE(pc::spectral_radius(pc::closed_loop_matrix(c.pl, c.t, c.e, fast.kv_max * (1 + 2e-6), c.r)), 1.0);
  }
}

// Schur–Cohn on polynomials with known roots: inside, on and outside the unit circle.
TEST(GainLimit, SchurCohnDecidesKnownRoots) {
  auto poly = [](std::initializer_list<std::complex<double>> roots) {
    Eigen::VectorXcd c = Eigen::VectorXcd::Zero(static_cast<Eigen::Index>(roots.size()) + 1);
    c(0) = 1.0;
    Eigen::Index i = 0;
    for (const auto l : roots) {
      for (Eigen::Index j = ++i; j > 0; --j) c(j) = c(j - 1) - l * c(j);
      c(0) = -l * c(0);
    }
    return Eigen::VectorXd(c.real());
  };
  auto stable = [](Eigen::VectorXd a) {
    Eigen::VectorXd w(a.size());
    return pc::schur_stable(a, w);
  };
  const std::complex<double> j(0.0, 1.0);
  EXPECT_TRUE(stable(poly({0.5, -0.9, 0.99 * j, -0.99 * j, 0.0})));
  EXPECT_TRUE(stable(poly({0.965, 0.97, 0.6 + 0.7 * j, 0.6 - 0.7 * j})));  // the PM loop's slow poles near 1
  EXPECT_FALSE(stable(poly({0.5, 1.01})));
  EXPECT_FALSE(stable(poly({0.5, -1.0})));  // on the circle is not stable
  EXPECT_FALSE(stable(poly({0.2, 0.7 + 0.72 * j, 0.7 - 0.72 * j})));  // |λ| = 1.004
}

// The modal learning check (learning_convergence) against the LU form it replaced on the same 72
// loops (kv = κ2/c = 8/c, r, the law's own settings): γ*, the DC and worst factors agree to 1e-9
// relative (both evaluate the same T(e^{jωdt}); the modal sum and the LU differ by rounding, and
// the form checks itself against the LU at four frequencies with that tolerance).
TEST(GainLimit, ModalLearningCheckEqualsTheLuForm) {
  for (const LoopCase& c : loop_cases()) {
    const double kv = 8.0 / c.pl.c;
    const pc::LearningCheck fast =
        pc::learning_convergence(c.pl, c.t, c.e, kv, c.r, c.pl, c.t.valve_lag_s, c.pl.c, 0.3, 0.05);
    const pc::LearningCheck ref =
        pc::learning_convergence_by_lu(c.pl, c.t, c.e, kv, c.r, c.pl, c.t.valve_lag_s, c.pl.c, 0.3, 0.05);
    ASSERT_NEAR(fast.gamma_max, ref.gamma_max, 1e-9 * std::abs(ref.gamma_max)) << "d " << c.t.sensor_delay_ticks;
    ASSERT_NEAR(fast.dc_factor, ref.dc_factor, 1e-9);
    ASSERT_NEAR(fast.worst_factor, ref.worst_factor, 1e-9);
    const pc::LearningCheck band =
        pc::learning_convergence(c.pl, c.t, c.e, kv, c.r, c.pl, c.t.valve_lag_s, c.pl.c, 0.3, 0.05, 600, true);
    ASSERT_EQ(band.gamma_max, fast.gamma_max);  // the band Q ≥ 1e-6 is all γ* reads
  }
}

namespace {
pc::detail::LoopPolynomial loop_polynomial(const LoopCase& c) {
  pc::detail::PlantMatrix Ad;
  pc::detail::PlantVector Bd;
  pc::detail::plant_zoh(c.pl, c.t, Ad, Bd);
  pc::detail::LoopPolynomial lp;
  pc::detail::loop_polynomial(Ad, Bd, c.t, c.e, c.r, lp);
  return lp;
}
}  // namespace

// det(zI − Φ(kv)) = p0 + kv·p1 in closed form (detail::loop_polynomial) against the expansion of
// Φ(kv)'s eigenvalues (balanced QR), on the 72 loops at kv = 0, a low gain, loop gain 0.5 and kv*:
// equal to 1e-12 of the largest coefficient (measured ≤ 3.4e-15; the eigenvalue expansion carries
// ~n·ε·cond of its own). ρ(Φ(0)) from the blocks equals the eigenvalues' to 1e-12, and
// p0_floor = Π(1 − |μ_i|) is a lower bound of |p0| on the unit circle (4096 points).
TEST(GainLimit, ClosedFormPolynomialEqualsTheEigenvalueExpansion) {
  for (const LoopCase& c : loop_cases()) {
    const pc::detail::LoopPolynomial lp = loop_polynomial(c);
    double rho0 = 0.0;
    (void)pc::detail::characteristic_polynomial(pc::closed_loop_matrix(c.pl, c.t, c.e, 0.0, c.r), &rho0);
    ASSERT_NEAR(lp.rho_at_zero, rho0, 1e-12);
    const double kv_star = pc::velocity_gain_limit(c.pl, c.t, c.e, c.r).kv_max;
    for (const double kv : {0.0, 1e3 / c.pl.c, 0.5 / (c.pl.c * c.t.dt_s), kv_star}) {
      const Eigen::VectorXd ref = pc::detail::characteristic_polynomial(pc::closed_loop_matrix(c.pl, c.t, c.e, kv, c.r));
      const Eigen::VectorXd p = lp.p0 + kv * lp.p1;
      ASSERT_EQ(p.size(), ref.size());
      ASSERT_LE((p - ref).cwiseAbs().maxCoeff(), 1e-12 * ref.cwiseAbs().maxCoeff())
          << "kind " << static_cast<int>(c.e.kind) << " lag " << c.t.valve_lag_s << " d " << c.t.sensor_delay_ticks << " kv " << kv;
    }
    double min_p0 = INFINITY;
    for (int i = 0; i < 4096; ++i) {
      const std::complex<double> z = std::polar(1.0, 2.0 * 3.14159265358979 * i / 4096.0);
      std::complex<double> v = 0.0;
      for (Eigen::Index k = lp.p0.size() - 1; k >= 0; --k) v = v * z + lp.p0(k);
      min_p0 = std::min(min_p0, std::abs(v));
    }
    ASSERT_GE(min_p0, lp.p0_floor * (1 - 1e-9));
  }
}

// The search's shortcuts give the same kv* bit for bit: 4 interleaved Schur–Cohn lanes with the
// two-level bisection vs one test at a time, and the Rouché skip of the scan below
// 0.99·p0_floor/Σ|p1_i| vs testing every scan point; the skipped range is stable by eigenvalues.
TEST(GainLimit, BatchedSearchAndRoucheSkipChangeNoBit) {
  for (const LoopCase& c : loop_cases()) {
    const pc::detail::LoopPolynomial lp = loop_polynomial(c);
    const Eigen::Index n = lp.p0.size() - 1;
    Eigen::VectorXd a(n + 1), w(n + 1), buf(8 * (n + 1));
    const double lo = 1e-6 / (c.pl.c * c.t.dt_s), below = 0.99 * lp.p0_floor / lp.p1.cwiseAbs().sum();
    pc::GainLimit one, four, skip;
    pc::detail::first_crossing<1>(one, lo, 1e12, 1e-6, [&](const double* kv, bool* ok, int) {
      a = lp.p0 + kv[0] * lp.p1;
      ok[0] = pc::schur_stable(a, w);
    });
    auto lanes = [&](const double* kv, bool* ok, int m) {
      pc::detail::schur_stable_lanes<4>(lp.p0.data(), lp.p1.data(), n, kv, ok, m, buf.data());
    };
    pc::detail::first_crossing<4>(four, lo, 1e12, 1e-6, lanes);
    pc::detail::first_crossing<4>(skip, lo, 1e12, 1e-6, lanes, below);
    ASSERT_EQ(four.kv_max, one.kv_max);
    ASSERT_EQ(skip.kv_max, one.kv_max);
    ASSERT_EQ(pc::velocity_gain_limit(c.pl, c.t, c.e, c.r).kv_max, one.kv_max);
    ASSERT_GT(below, 0.0);
    for (const double f : {0.1, 1.0})
      ASSERT_LT(pc::spectral_radius(pc::closed_loop_matrix(c.pl, c.t, c.e, f * below, c.r)), 1.0);
  }
}

// A 20 µs tick (the quasi-continuous configs): the loop's poles cluster at z = 1, a coefficient
// rounding could move the crossing by more than the bracket, so kv* is verified by eigenvalues
// there; it still equals the eigenvalue search within the bracket and is stable.
TEST(GainLimit, ClusteredPolesAtTwentyMicrosecondsStillMatchTheEigenvalueSearch) {
  pc::LoopEstimator fd;
  fd.kind = pc::LoopEstimatorKind::filtered_difference;
  fd.fd_alpha = pc::FilteredDifference(2e-5, 20.0).alpha();
  for (const pc::LoopPlant& pl : {high_branch(), low_branch()})
    for (const pc::LoopEstimator& e : {pc::LoopEstimator{}, fd}) {
      const pc::LoopTiming t{2e-5, 0.01, 0};
      const pc::GainLimit fast = pc::velocity_gain_limit(pl, t, e, 3.0);
      const pc::GainLimit ref = pc::velocity_gain_limit_by_eigenvalues(pl, t, e, 3.0);
      ASSERT_NEAR(fast.kv_max, ref.kv_max, 1e-6 * ref.kv_max);
      ASSERT_LT(pc::spectral_radius(pc::closed_loop_matrix(pl, t, e, fast.kv_max, 3.0)), 1.0);
    }
}

// One LearningGrid shared by many checks gives what each check computes with its own grid, and a
// grid for another tick is refused.
TEST(GainLimit, SharedLearningGridEqualsAGridPerCheck) {
  const pc::LearningGrid grid(1e-3, 0.05, 600, true);
  for (const LoopCase& c : loop_cases()) {
    const double kv = 8.0 / c.pl.c;
    const pc::LearningCheck own =
        pc::learning_convergence(c.pl, c.t, c.e, kv, c.r, c.pl, c.t.valve_lag_s, c.pl.c, 0.3, 0.05, 600, true);
    const pc::LearningCheck shared =
        pc::learning_convergence(grid, c.pl, c.t, c.e, kv, c.r, c.pl, c.t.valve_lag_s, c.pl.c, 0.3);
    ASSERT_EQ(shared.gamma_max, own.gamma_max);
    ASSERT_EQ(shared.worst_factor, own.worst_factor);
    ASSERT_EQ(shared.dc_factor, own.dc_factor);
  }
  const LoopCase c = loop_cases().front();
  EXPECT_THROW((void)pc::learning_convergence(pc::LearningGrid(2e-3, 0.05), c.pl, c.t, c.e, 1e4, 0.0, c.pl, 0.0, c.pl.c, 0.3),
               std::invalid_argument);
}
