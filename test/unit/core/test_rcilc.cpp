// RCILC (16)–(17): definitions, σ̇ against finite differences, determinism, allocation,
// and closed-loop behaviour on the reduced model (3) integrated finely.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <numbers>
#include <vector>

#include "pmilc/core/physical_model.hpp"
#include "pmilc/core/rcilc_paper.hpp"
#include "pmilc/core/reduced_model.hpp"
#include "test_support/alloc_counter.hpp"

using namespace pmilc::core;

namespace {

RcilcGains paper_sim_gains() {
  RcilcGains g;  // V.B: kb = (0.01, 0.024), κ1 = 3, κ2 = 10, p = 1e6, q = 5e4, α, β, g_min as printed
  g.kb1 = 0.01; g.kb2 = 0.024; g.kappa1 = 3.0; g.kappa2 = 10.0; g.p = 1e6; g.q = 5e4;
  g.g_min = 5.87e-4; g.alpha = 3.9e-4; g.beta = 2.02;
  return g;
}

// A smooth trajectory with x2 = ẋ1 exactly, near a sine reference.
struct Traj {
  SineReference ref{0.02, 0.02, 1.0, -std::numbers::pi / 2};
  double x1(double t) const { return ref.at(t).x1 + 0.006 * std::sin(3.0 * t + 0.3); }
  double x2(double t) const { return ref.at(t).x2 + 0.018 * std::cos(3.0 * t + 0.3); }
};

RcilcOutput eval(const RcilcGains& g, const RcilcOptions& o, const Traj& tr, double t) {
  RcilcStepInput in;
  in.x1 = tr.x1(t);
  in.x2 = tr.x2(t);
  in.ref = tr.ref.at(t);
  return rcilc_step(g, o, in);
}

}  // namespace

TEST(Rcilc, ErrorDefinitionsByHand) {
  const RcilcGains g = paper_sim_gains();
  RcilcStepInput in;
  in.x1 = 0.012; in.x2 = 0.05;
  in.ref = {0.007, 0.04, 0.3};
  const RcilcOutput o = rcilc_step(g, RcilcOptions{}, in);
  const double z1 = 0.005, z1dot = 0.01;
  const double c1 = std::pow(std::cos(std::numbers::pi * z1 * z1 / (2 * g.kb1 * g.kb1)), 2);  // cos²(π/8)
  const double sigma = 0.04 - 3.0 * z1 * c1;
  // tolerances: a few ulps of the operands (≤ 1e-16 m scale)
  EXPECT_NEAR(o.z1, z1, 1e-17);
  EXPECT_NEAR(o.z1dot, z1dot, 1e-17);
  EXPECT_NEAR(o.sigma, sigma, 1e-16);
  EXPECT_NEAR(o.z2, 0.05 - sigma, 1e-16);
  // (16b) with u_prev = 0: u_ilc = −p·z2·cos⁻²(π z2²/(2kb2²))
  const double z2 = 0.05 - sigma;
  const double sec2 = 1.0 / std::pow(std::cos(std::numbers::pi * z2 * z2 / (2 * g.kb2 * g.kb2)), 2);
  EXPECT_NEAR(o.u_ilc, -g.p * z2 * sec2, 1e-9 * std::abs(g.p * z2 * sec2));
  // (16c) with θ̂_prev = 0: θ̂ = q z2 z̄ cos⁻²
  EXPECT_NEAR(o.theta_hat(0), g.q * z2 * sec2 * z1, 1e-12 * std::abs(g.q * z2 * sec2 * z1));
  EXPECT_NEAR(o.theta_hat(1), g.q * z2 * sec2 * z1dot, 1e-12 * std::abs(g.q * z2 * sec2 * z1dot));
  EXPECT_DOUBLE_EQ(o.u, o.u_ilc + o.u_r);
  EXPECT_NEAR(o.margin1, 0.5, 1e-15);
  EXPECT_FALSE(o.breached1 || o.breached2);
}

TEST(Rcilc, RobustPartByHand) {
  // (16a) with |θ̂ᵀz̄|·sgn(z2): every term recomputed here independently.
  RcilcGains g = paper_sim_gains();
  RcilcStepInput in;
  in.x1 = -0.003; in.x2 = -0.02;
  in.ref = {0.001, -0.01, -0.2};
  in.u_ilc_prev = 1000.0;
  in.theta_hat_prev = {-50.0, 20.0};
  const RcilcOutput o = rcilc_step(g, RcilcOptions{}, in);
  const double pi = std::numbers::pi;
  const double z1 = -0.004, z1d = -0.01;
  const double c1 = std::pow(std::cos(pi * z1 * z1 / (2 * 1e-4)), 2);
  const double z2 = in.x2 - (in.ref.x2 - 3.0 * z1 * c1);
  const double s = z2 > 0 ? 1.0 : -1.0;
  const double sec2z2 = 1 / std::pow(std::cos(pi * z2 * z2 / (2 * g.kb2 * g.kb2)), 2);
  const double u_ilc = 1000.0 - g.p * z2 * sec2z2;
  const double th1 = -50.0 + g.q * z2 * sec2z2 * z1, th2 = 20.0 + g.q * z2 * sec2z2 * z1d;
  const double dc1 = -(pi * z1 / 1e-4) * std::sin(pi * z1 * z1 / 1e-4);
  const double sigdot = in.ref.x2dot - 3.0 * (c1 + z1 * dc1) * z1d;
  const double nz = std::hypot(z1, z1d);
  const double ur = -(1 / g.g_min) * (g.alpha * std::abs(u_ilc) * s * nz + g.beta * s * nz +
                                      std::abs(th1 * z1 + th2 * z1d) * s + std::abs(in.ref.x2dot - sigdot) * s +
                                      g.kappa2 * z2 +
                                      z1 * (z1 * z2 > 0 ? 1 : -1) * std::pow(std::cos(pi * z2 * z2 / (2 * g.kb2 * g.kb2)), 2) /
                                          std::pow(std::cos(pi * z1 * z1 / (2e-4)), 2));
  // tolerance: relative 1e-12 (different but equivalent operation order)
  EXPECT_NEAR(o.u_ilc, u_ilc, 1e-12 * std::abs(u_ilc));
  EXPECT_NEAR(o.u_r, ur, 1e-12 * std::abs(ur));
  EXPECT_NEAR(o.sigma_dot, sigdot, 1e-12);
  // the robust part opposes z2 (stabilising direction for g > 0)
  EXPECT_LT(o.u_r * z2, 0.0);
}

TEST(Rcilc, SigmaDotIsExactDerivativeBothForms) {
  const RcilcGains g = paper_sim_gains();
  const Traj tr;
  const double h = 1e-5;  // s
  for (SigmaForm form : {SigmaForm::squared, SigmaForm::linear}) {
    RcilcOptions o;
    o.sigma_form = form;
    // Bound |σ'''| with a coarse third difference (step 1e-3) over the trajectory, ×2 safety.
    double m3 = 0.0;
    for (double t = 0.0; t < 1.0; t += 0.01) {
      const double H = 1e-3;
      auto s = [&](double tt) { return eval(g, o, tr, tt).sigma; };
      m3 = std::max(m3, std::abs(s(t + 2 * H) - 2 * s(t + H) + 2 * s(t - H) - s(t - 2 * H)) / (2 * H * H * H));
    }
    // central FD truncation h²/6·|σ'''| plus rounding ~ 4·eps·|σ|/h (|σ| < 0.2 m/s)
    const double tol = 2.0 * m3 * h * h / 6.0 + 4.0 * 2.2e-16 * 0.2 / h;
    double worst = 0.0, worst_printed = 0.0;
    for (double t = 0.0; t < 1.0; t += 0.0137) {
      const double fd = (eval(g, o, tr, t + h).sigma - eval(g, o, tr, t - h).sigma) / (2 * h);
      const RcilcOutput out = eval(g, o, tr, t);
      EXPECT_NEAR(out.sigma_dot, fd, tol) << "t = " << t;
      worst = std::max(worst, std::abs(out.sigma_dot - fd));
      // (17) as printed (π z1 instead of π z1² in the last term)
      const double z1 = out.z1, z1d = out.z1dot, kb = g.kb1, pi = std::numbers::pi;
      const double printed = tr.ref.at(t).x2dot - g.kappa1 * z1d * std::pow(std::cos(pi * z1 * z1 / (2 * kb * kb)), 2) +
                             g.kappa1 * pi * z1 / (kb * kb) * std::sin(pi * z1 * z1 / (kb * kb)) * z1d;
      worst_printed = std::max(worst_printed, std::abs(printed - fd));
    }
    if (form == SigmaForm::squared) {
      // the misprint is not a rounding matter: it is off by far more than the FD tolerance
      EXPECT_GT(worst_printed, 100.0 * tol);
    }
    std::cout << "sigma form " << (form == SigmaForm::squared ? "squared" : "linear") << ": max|σ̇ − FD| = " << worst
              << " (tol " << tol << "), printed (17) max err = " << worst_printed << "\n";
  }
}

TEST(Rcilc, BitIdenticalRepeatedSteps) {
  const RcilcGains g = paper_sim_gains();
  RcilcOptions o;
  RcilcStepInput in;
  in.x1 = 0.0031; in.x2 = -0.0123; in.ref = {0.0011, 0.02, -0.7};
  in.u_ilc_prev = 12345.678; in.theta_hat_prev = {-33.3, 4.4};
  const RcilcOutput a = rcilc_step(g, o, in);
  for (int i = 0; i < 1000; ++i) {
    const RcilcOutput b = rcilc_step(g, o, in);
    ASSERT_EQ(0, std::memcmp(&a.u, &b.u, sizeof(double)));
    ASSERT_EQ(0, std::memcmp(&a.u_r, &b.u_r, sizeof(double)));
    ASSERT_EQ(0, std::memcmp(&a.sigma_dot, &b.sigma_dot, sizeof(double)));
    ASSERT_EQ(0, std::memcmp(a.theta_hat.data(), b.theta_hat.data(), 2 * sizeof(double)));
  }
}

TEST(Rcilc, NonFiniteInputDoesNotEscape) {
  const RcilcGains g = paper_sim_gains();
  RcilcStepInput in;
  in.x1 = std::nan("");
  in.u_ilc_prev = 5e5;  // also out of the proj bound: projected
  const RcilcOutput o = rcilc_step(g, RcilcOptions{}, in);
  EXPECT_TRUE(o.input_nonfinite);
  EXPECT_EQ(o.u, g.u_ilc_bound);
  EXPECT_EQ(o.u_ilc, g.u_ilc_bound);
  EXPECT_TRUE(o.theta_hat.allFinite());
  // a breached barrier: finite, flagged
  in.x1 = 0.5;
  const RcilcOutput b = rcilc_step(g, RcilcOptions{}, in);
  EXPECT_TRUE(b.breached1);
  EXPECT_TRUE(std::isfinite(b.u) && b.theta_hat.allFinite());
}

TEST(Rcilc, OptionsBoundaryLayerAndCap) {
  RcilcGains g = paper_sim_gains();
  g.alpha = 0.0;  // so the sgn-weighted terms do not depend on u_ilc (which the cap changes)
  RcilcStepInput in;
  in.x1 = 0.002;
  in.x2 = -0.0055;  // z1 = 0.002, ż1 = −0.0055, z2 = ż1 + κ1 z1 c1 ≈ +4.9e-4 m/s: inside a 1e-3 layer
  RcilcOptions exact, bl, cap;
  bl.sign = SignFunction::boundary_layer;
  bl.sign_width_z2 = 1e-3;
  cap.cap_gains = true;
  cap.max_ilc_gain = 1e5;  // < p = 1e6: active
  cap.max_robust_gain = 1e3;  // < κ2/g_min ≈ 1.7e4: active
  const RcilcOutput oe = rcilc_step(g, exact, in), ob = rcilc_step(g, bl, in), oc = rcilc_step(g, cap, in);
  ASSERT_GT(oe.z2, 0.0);
  ASSERT_LT(oe.z2, 1e-3);
  // L = u_r + (κ2/g_min)·z2 is the part weighted by sgn(z2); the boundary layer scales it by z2/w.
  const double Le = oe.u_r + g.kappa2 / g.g_min * oe.z2;
  const double Lb = ob.u_r + g.kappa2 / g.g_min * ob.z2;
  // tolerance: relative 1e-12 (same operations, one extra multiply)
  EXPECT_NEAR(Lb, Le * (oe.z2 / 1e-3), 1e-12 * std::abs(Le));
  EXPECT_NE(Le, 0.0);
  // The caps replace p·cos⁻² and κ2/g_min by the cap values.
  EXPECT_NEAR(oc.u_ilc, -1e5 * oc.z2, 1e-15);
  EXPECT_NEAR(oc.u_r, Le - 1e3 * oc.z2, 1e-12 * std::abs(Le));
  EXPECT_EQ(oc.ilc_gain, 1e5);
  EXPECT_TRUE(oc.gain_capped);
  EXPECT_FALSE(oe.gain_capped);
  EXPECT_TRUE(exact.is_paper_variant());
  EXPECT_FALSE(bl.is_paper_variant());
  EXPECT_FALSE(cap.is_paper_variant());
}

TEST(RcilcController, KindChannelsMemoryAndZeroAllocations) {
  const std::size_t N = 1000;
  RcilcController c(paper_sim_gains(), RcilcOptions{}, N);
  EXPECT_EQ(c.kind(), ControllerKind::rcilc_paper);
  RcilcOptions bl; bl.sign = SignFunction::boundary_layer;
  // Issue 16: a variant of the paper's law used to report the product law's kind ("rcilc"), whose
  // buffers (2 channels) it cannot read; it is this file's law with options, so rcilc_paper.
  EXPECT_EQ(RcilcController(paper_sim_gains(), bl, N).kind(), ControllerKind::rcilc_paper);
  EXPECT_NE(RcilcController(paper_sim_gains(), bl, N).kind(), ControllerKind::rcilc_sampled);
  ASSERT_EQ(c.channel_count(), 3u);
  EXPECT_EQ(c.channel_name(0), "u_ilc");
  EXPECT_EQ(c.channel_name(1), "theta_hat_1");
  EXPECT_EQ(c.channel_name(2), "theta_hat_2");
  EXPECT_EQ(c.channel_name(3), "");

  // Step equals the pure function on the previous-trial memory.
  c.memory().previous_trial_mutable()(5, 0) = 777.0;
  TickInput ti; ti.k = 5; ti.x = {0.001, 0.002}; ti.ref = {0.0, 0.001, 0.0};
  TickOutput to;
  c.step(ti, to);
  RcilcStepInput si; si.x1 = 0.001; si.x2 = 0.002; si.ref = ti.ref; si.u_ilc_prev = 777.0;
  const RcilcOutput ref = rcilc_step(paper_sim_gains(), RcilcOptions{}, si);
  EXPECT_EQ(to.u, ref.u);
  EXPECT_EQ(c.memory().current(5, 0), ref.u_ilc);
  c.end_trial();
  EXPECT_EQ(c.memory().previous(5, 0), ref.u_ilc);

  if (!pmilc::test::counts_malloc()) GTEST_SKIP() << "malloc owned by the sanitizer runtime";
  double acc = 0.0;
  pmilc::test::AllocationScope scope;
  for (std::size_t i = 0; i < 100000; ++i) {
    ti.k = i % N;
    ti.x.x1 = 0.004 * std::sin(1e-3 * static_cast<double>(i));
    ti.x.x2 = 0.01 * std::cos(1e-3 * static_cast<double>(i));
    c.step(ti, to);
    acc += to.u;
    if (ti.k == N - 1) c.end_trial();
  }
  EXPECT_EQ(scope.allocations(), 0u);
  EXPECT_TRUE(std::isfinite(acc));
}

// ---------------------------------------------------------------- closed loop
namespace {

struct TrialStats {
  double max_z1 = 0, max_z2 = 0, max_z1dot = 0, ise_z1 = 0, max_u = 0;
  bool breached = false;
};

// Reduced model (3) at P0 = 1.8e5 Pa (inflation branch), d = 0, RK4 with the input held
// over each step (ZOH), the law evaluated every step. Alignment: trials run back to back.
std::vector<TrialStats> run_closed_loop(const RcilcGains& g, const RcilcOptions& o, double dt, double T, int trials,
                                        auto ref_at, int substeps = 1) {
  const ReducedModel m = reduce(PhysicalParams{}, 1.8e5, DampingBranch::inflation);
  const auto N = static_cast<std::size_t>(std::llround(T / dt));
  RcilcController c(g, o, N);
  double x1 = 0.0, x2 = 0.0;
  std::vector<TrialStats> out;
  for (int i = 0; i < trials; ++i) {
    TrialStats s;
    for (std::size_t k = 0; k < N; ++k) {
      TickInput ti;
      ti.k = k;
      ti.x = {x1, x2};
      ti.ref = ref_at(static_cast<double>(k) * dt);
      TickOutput to;
      c.step(ti, to);
      s.max_z1 = std::max(s.max_z1, std::abs(to.z1));
      s.max_z2 = std::max(s.max_z2, std::abs(to.z2));
      s.max_z1dot = std::max(s.max_z1dot, std::abs(to.z1dot));
      s.max_u = std::max(s.max_u, std::abs(to.u));
      s.ise_z1 += to.z1 * to.z1 * dt;
      s.breached = s.breached || to.barrier_breached;
      const double u = to.u;
      const double hs = dt / substeps;
      auto f = [&](double a, double b, double& da, double& db) { da = b; db = m.acceleration(a, b, u); };
      for (int j = 0; j < substeps; ++j) {
        double k1a, k1b, k2a, k2b, k3a, k3b, k4a, k4b;
        f(x1, x2, k1a, k1b);
        f(x1 + 0.5 * hs * k1a, x2 + 0.5 * hs * k1b, k2a, k2b);
        f(x1 + 0.5 * hs * k2a, x2 + 0.5 * hs * k2b, k3a, k3b);
        f(x1 + hs * k3a, x2 + hs * k3b, k4a, k4b);
        x1 += hs / 6 * (k1a + 2 * k2a + 2 * k3a + k4a);
        x2 += hs / 6 * (k1b + 2 * k2b + 2 * k3b + k4b);
      }
    }
    c.end_trial();
    out.push_back(s);
  }
  return out;
}

void print(const char* name, const std::vector<TrialStats>& st) {
  for (std::size_t i = 0; i < st.size(); ++i)
    std::cout << name << " trial " << i + 1 << ": max|z1| = " << st[i].max_z1 << " m, max|z2| = " << st[i].max_z2
              << " m/s, max|ż1| = " << st[i].max_z1dot << ", ∫z1² = " << st[i].ise_z1 << ", max|u| = " << st[i].max_u
              << (st[i].breached ? "  BREACHED" : "") << "\n";
}

}  // namespace

// Sign check: with the reference held at a constant, the printed signs of (16b)/(16c)
// (u_ilc −= p z2 …, θ̂ += q z2 z̄ …) must drive |z| down over trials: u > 0 raises P,
// contracts the muscle (g > 0) so a positive z2 needs a negative correction.
TEST(RcilcClosedLoop, PrintedSignsReduceErrorWithHeldReference) {
  RcilcGains g = paper_sim_gains();
  g.u_ilc_bound = 2e5;
  const auto held = [](double) { return RefSample{0.005, 0.0, 0.0}; };
  const auto st = run_closed_loop(g, RcilcOptions{}, 20e-6, 0.2, 6, held);
  print("held", st);
  // ∫z1² falls every trial, and by trial 6 to < 1/4 of trial 1 (measured ≈ 0.19 at writing; 1/4 leaves margin).
  for (std::size_t i = 1; i < st.size(); ++i) EXPECT_LT(st[i].ise_z1, st[i - 1].ise_z1) << "trial " << i + 1;
  EXPECT_LT(st.back().ise_z1, 0.25 * st.front().ise_z1);
  for (const auto& s : st) EXPECT_FALSE(s.breached);
  // The opposite learning sign (p, q < 0) makes p·cos⁻² a positive feedback: it leaves the barrier in trial 1.
  RcilcGains flipped = g;
  flipped.p = -g.p;
  flipped.q = -g.q;
  const auto sf = run_closed_loop(flipped, RcilcOptions{}, 20e-6, 0.2, 1, held);
  print("flipped", sf);
  EXPECT_TRUE(sf[0].breached);
}

// The paper variant with the V.B gains, on the reduced model at a 20 µs step.
TEST(RcilcClosedLoop, PaperVariantOnReducedModelQuasiContinuous) {
  RcilcGains g = paper_sim_gains();
  const SineReference ref;  // (45): 0.02 sin(2πt − π/2) + 0.02, f = 1 Hz
  // ū_ilc ≥ sup|u_r|: u_r from (6) with d = 0, computed along the reference here.
  const ReducedModel m = reduce(PhysicalParams{}, 1.8e5, DampingBranch::inflation);
  double sup_ur = 0.0;
  for (double t = 0; t < 1.0; t += 1e-4) {
    const RefSample r = ref.at(t);
    sup_ur = std::max(sup_ur, std::abs((r.x2dot + m.Kbar * r.x1 + m.Bbar * r.x2) / m.input_gain(r.x1, r.x2)));
  }
  g.u_ilc_bound = 1.1 * sup_ur;
  g.theta_bound = {1.5 * m.Kbar, 1.5 * m.Bbar};
  std::cout << "sup|u_r| = " << sup_ur << " Pa\n";
  const auto st = run_closed_loop(g, RcilcOptions{}, 20e-6, 1.0, 10, [&](double t) { return ref.at(t); });
  print("paper-sim 20us", st);
  for (const auto& s : st) {
    EXPECT_LT(s.max_z1, g.kb1);
    EXPECT_FALSE(s.breached);
  }
  // Theorem 1's claim, observed: max|z1| and ∫z1² fall every trial (no tolerance: strict monotone).
  for (std::size_t i = 1; i < st.size(); ++i) {
    EXPECT_LT(st[i].max_z1, st[i - 1].max_z1) << "trial " << i + 1;
    EXPECT_LT(st[i].ise_z1, st[i - 1].ise_z1) << "trial " << i + 1;
  }
}

// Same law and gains at the daemon's 1 kHz tick (plant RK4 at 20 µs substeps, ZOH):
// a measurement, reported to the lead, with its assertion on what is seen.
TEST(RcilcClosedLoop, PaperVariantAt1kHz) {
  RcilcGains g = paper_sim_gains();
  const SineReference ref;
  g.u_ilc_bound = 8.3e5;  // 1.1 × sup|u_r| of the test above
  const ReducedModel m = reduce(PhysicalParams{}, 1.8e5, DampingBranch::inflation);
  g.theta_bound = {1.5 * m.Kbar, 1.5 * m.Bbar};
  const auto st = run_closed_loop(g, RcilcOptions{}, 1e-3, 1.0, 3, [&](double t) { return ref.at(t); }, 50);
  print("paper-sim 1kHz", st);
  // Observed (and reported, not hidden): at 1 kHz the printed law leaves its z2 barrier in
  // trial 1 although it does not at 20 µs (test above). This guards the documented finding;
  // if a change to the law makes it pass at 1 kHz, update docs/paper-notes.md with it.
  EXPECT_TRUE(st[0].breached);
  // With the product options (caps + boundary layer) at their defaults, a measurement only:
  RcilcOptions product;
  product.cap_gains = true;
  product.sign = SignFunction::boundary_layer;
  product.sign_width_z2 = 5e-3;
  const auto sc = run_closed_loop(g, product, 1e-3, 1.0, 3, [&](double t) { return ref.at(t); }, 50);
  print("capped+boundary-layer 1kHz", sc);
}
