// Parameter validation: one test per rule, and several violations at once.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "pmilc/core/validation.hpp"

using namespace pmilc::core;

namespace {
// The paper's V.B set, with bounds the model needs (sup|u_r| ≈ 7.56e5 Pa on the reduced model).
RcilcValidationInput paper_sim() {
  RcilcValidationInput in;
  in.ks1 = 0.05; in.ks2 = 0.18; in.kc1 = 0.04; in.kc2 = 0.02 * 2 * 3.141592653589793;  // max|x_r2| of (45)
  in.gains.u_ilc_bound = 8.3e5; in.needed_u_ilc_bound = 7.57e5;
  in.gains.theta_bound = {1900.0, 850.0}; in.needed_theta_bound = {1265.3, 569.3};
  in.N = 1000; in.dt_s = 1e-3; in.T_s = 1.0;
  return in;
}
bool has(const std::vector<Violation>& v, const std::string& key, const std::string& fragment = "") {
  return std::any_of(v.begin(), v.end(), [&](const Violation& x) {
    return x.key == key && x.message.find(fragment) != std::string::npos && x.message.rfind(key, 0) == 0 &&
           x.message.find('\n') == std::string::npos;
  });
}
}  // namespace

TEST(Validation, PaperSimSetPasses) {
  const auto v = validate_rcilc(paper_sim());
  for (const auto& x : v) ADD_FAILURE() << x.message;
  EXPECT_TRUE(v.empty());
}

TEST(Validation, Eq15Kb1) {
  auto in = paper_sim();
  in.gains.kb1 = 0.011;  // > ks1 − kc1 = 0.01
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.kb1", "ks1 − kc1 = 0.01"));
}

TEST(Validation, Eq15Kb2) {
  auto in = paper_sim();
  in.gains.kb2 = 0.025;  // > 0.18 − 0.12566 − 3·0.01 = 0.024336
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.kb2", "0.0243363"));
  EXPECT_EQ(v.size(), 1u);
}

TEST(Validation, KcBelowKs) {
  auto in = paper_sim();
  in.kc2 = 0.2;
  EXPECT_TRUE(has(validate_rcilc(in), "constraints.kc2", "must be < constraints.ks2"));
}

TEST(Validation, KbPositive) {
  auto in = paper_sim();
  in.gains.kb1 = 0.0;
  in.gains.kb2 = -1.0;
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.kb1", "> 0"));
  EXPECT_TRUE(has(v, "controller.rcilc.kb2", "> 0"));
}

TEST(Validation, GainsPositiveAndFinite) {
  for (const char* name : {"kappa1", "kappa2", "p", "q", "g_min"}) {
    auto in = paper_sim();
    RcilcGains& g = in.gains;
    double* field = std::string(name) == "kappa1" ? &g.kappa1
                    : std::string(name) == "kappa2" ? &g.kappa2
                    : std::string(name) == "p"      ? &g.p
                    : std::string(name) == "q"      ? &g.q
                                                    : &g.g_min;
    *field = 0.0;
    EXPECT_TRUE(has(validate_rcilc(in), std::string("controller.rcilc.") + name, "> 0")) << name;
    *field = std::nan("");
    EXPECT_TRUE(has(validate_rcilc(in), std::string("controller.rcilc.") + name, "nan")) << name;
  }
  auto in = paper_sim();
  in.gains.alpha = -1.0;
  EXPECT_TRUE(has(validate_rcilc(in), "controller.rcilc.alpha", "≥ 0"));
}

TEST(Validation, ProjBoundsCoverModel) {
  auto in = paper_sim();
  in.gains.u_ilc_bound = 4.2e5;  // < sup|u_r| = 7.57e5
  in.gains.theta_bound(1) = 500.0;
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.u_ilc_bound", "757000"));
  EXPECT_TRUE(has(v, "controller.rcilc.theta_bound[2]", "569.3"));
  EXPECT_FALSE(has(v, "controller.rcilc.theta_bound[1]"));
}

TEST(Validation, PropertyOneWhenModelGivesInfG) {
  auto in = paper_sim();
  in.model_g_inf = 3.77e-5;  // inf g over |x1| ≤ 0.05, |x2| ≤ 0.18 at P0 = 1.8e5 (docs/paper-notes.md)
  EXPECT_TRUE(has(validate_rcilc(in), "controller.rcilc.g_min", "Property 1"));
}

TEST(Validation, TrialLength) {
  auto in = paper_sim();
  in.N = 999;
  EXPECT_TRUE(has(validate_rcilc(in), "trial.N", "must equal T = 1 s"));
  in.N = 1000;
  in.dt_s = 0.0;
  EXPECT_TRUE(has(validate_rcilc(in), "trial.dt", "> 0"));
}

TEST(Validation, OptionWidthsAndCaps) {
  auto in = paper_sim();
  in.options.sign = SignFunction::boundary_layer;
  in.options.sign_width_z2 = 0.0;
  in.options.cap_gains = true;
  in.options.max_ilc_gain = -1.0;
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.sign_width_z2"));
  EXPECT_TRUE(has(v, "controller.rcilc.max_ilc_gain"));
}

TEST(Validation, ReportsAllViolationsAtOnce) {
  auto in = paper_sim();
  in.gains.kb1 = 0.02;        // (15) kb1
  in.gains.p = -1.0;          // gain
  in.gains.u_ilc_bound = 1e3; // proj
  in.kc1 = 0.06;              // kc1 ≥ ks1 (and then kb1 ≤ ks1 − kc1 < 0 again)
  in.T_s = 2.0;               // N·dt ≠ T
  const auto v = validate_rcilc(in);
  EXPECT_TRUE(has(v, "controller.rcilc.kb1"));
  EXPECT_TRUE(has(v, "controller.rcilc.p"));
  EXPECT_TRUE(has(v, "controller.rcilc.u_ilc_bound"));
  EXPECT_TRUE(has(v, "constraints.kc1"));
  EXPECT_TRUE(has(v, "trial.N"));
  EXPECT_GE(v.size(), 5u);
}
