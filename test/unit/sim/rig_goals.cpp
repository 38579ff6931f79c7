// Issue 9's goals on the SHIPPED scenarios, configs/rig-realistic{,-10kg,-noload,-model-error}.toml,
// loaded as pmilc-sim loads them (one [controller.sampled] for all four: checked first), 100 trials
// back to back at 1 kHz, measured on the TRUE plant state like study/runner.cpp, plus the law's own
// barrier flag and its gain bound in every tick. Sensor seed 7: docs/control.md's tables use seeds
// 1–3, so nothing here is fitted to this noise. Thresholds are the goals, not measured
// values (measured on seeds 1–3 they hold with margin: docs/control.md). ~1–2 s per scenario.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pmilc/config/scenario.hpp"
#include "pmilc/core/model_inverse.hpp"
#include "pmilc/core/rcilc_paper.hpp"  // sigma_factor (the runner's σ of II.B)
#include "pmilc/core/rcilc_sampled.hpp"
#include "pmilc/sim/sim_backend.hpp"
#include "pmilc/laws/factory.hpp"
#include "pmilc/study/sim_settings.hpp"

namespace pc = pmilc::core;
namespace cfg = pmilc::config;

namespace {

constexpr int kTrials = 100;
constexpr std::uint64_t kSeed = 7;

cfg::Scenario load(const std::string& name) {
  return cfg::load_scenario(std::string(PMILC_CONFIGS_DIR) + "/" + name + ".toml");
}

struct RigRun {
  std::int64_t violations = 0;       // ticks outside (9) |x1| < ks1, |x2| < ks2, every trial
  std::int64_t breaches_from_2 = 0;  // ticks with |z1| ≥ kb1 or |z2| ≥ kb2 (true state) or the law's flag, trials ≥ 2
  std::vector<double> max_z1;        // max|z1| per trial, true state [m]
  double worst_gain_ratio = 0.0;     // max over ticks of kv_eff / kv*_k
  double tv_u_last = 0.0;            // TV of u in the last trial [Pa]
  double tv_exact = 0.0;             // TV over one trial of the exact u_r = P_k − P0 of the model (1)/(44) [Pa]
};

RigRun run(cfg::Scenario s) {
  s.sensor.seed = kSeed;
  RigRun r;
  std::unique_ptr<pc::Controller> law = pmilc::laws::make_controller(s);
  auto* rc = dynamic_cast<pc::SampledRcilc*>(law.get());
  if (rc == nullptr) {
    ADD_FAILURE() << s.name << ": controller.kind is not the product's rcilc";
    return r;
  }
  const pc::ReferenceTrajectory ref = s.sampled_reference();
  const std::size_t N = ref.size();
  const std::vector<double> P = pc::invert_along_reference(s.plant.params, s.plant.P0_Pa, ref).P_Pa;
  for (std::size_t k = 1; k < N; ++k) r.tv_exact += std::abs(P[k] - P[k - 1]);
  pmilc::sim::SimBackend plant(pmilc::study::make_sim_settings(s));
  std::unique_ptr<pc::VelocityEstimator> est;
  if (s.estimator.kind != pmilc::config::EstimatorKind::plant_state) est = pmilc::laws::make_estimator(s, &plant);
  std::string err;
  if (!plant.configure(&err) || !plant.activate(&err) || !est) {
    ADD_FAILURE() << s.name << ": " << err << (est ? "" : " (rig scenarios measure velocity, no plant-state)");
    return r;
  }
  const double P0 = s.plant.P0_Pa, kb1 = s.controller.barrier.kb1_m, kb2 = s.controller.barrier.kb2_mps;
  const double kappa1 = s.controller.barrier.kappa1;
  const auto tick_ns = static_cast<std::int64_t>(std::llround(s.controller.dt_s * 1e9));
  std::int64_t now = 0;
  pmilc::hal::SensorSample sample;
  (void)plant.read(now, sample);
  est->reset(sample.position_m);
  double u_prev = 0.0;
  for (int trial = 1; trial <= kTrials; ++trial) {
    double worst = 0.0, tv = 0.0;
    for (std::size_t k = 0; k < N; ++k) {
      const pmilc::sim::TrueState ts = plant.true_state();
      (void)plant.read(now, sample);
      const pc::StateEstimate e = est->update(sample.position_m, u_prev);
      pc::TickInput in;
      in.k = k;
      in.ref = ref[k];
      in.x = {e.x1_hat, e.x2_hat};
      pc::TickOutput out;
      law->step(in, out);
      (void)plant.write(now, pmilc::hal::ValveCommand{P0 + out.u, true});
      now += tick_ns;
      if (k > 0) tv += std::abs(out.u - u_prev);
      u_prev = out.u;
      const double z1 = ts.x_m - ref[k].x1;
      const pc::SigmaFactor sf = pc::sigma_factor(z1, kb1, pc::SigmaForm::squared);
      const double z2 = ts.v_mps - (ref[k].x2 - kappa1 * z1 * sf.c);
      if (std::abs(ts.x_m) >= s.constraints.ks1_m || std::abs(ts.v_mps) >= s.constraints.ks2_mps) ++r.violations;
      if (trial >= 2 && (std::abs(z1) >= kb1 || std::abs(z2) >= kb2 || out.barrier_breached)) ++r.breaches_from_2;
      worst = std::max(worst, std::abs(z1));
      r.worst_gain_ratio = std::max(r.worst_gain_ratio, rc->last_output().gain_ratio);
    }
    law->end_trial();
    r.max_z1.push_back(worst);
    r.tv_u_last = tv;
  }
  return r;
}

// max over trials from..kTrials (1-based) of max|z1| [m].
double worst_from(const RigRun& r, int from) {
  return *std::max_element(r.max_z1.begin() + (from - 1), r.max_z1.end());
}

// The goals every rig scenario shares: (9) in every tick, no breach from trial 2, kv ≤ η·kv* in
// every tick (η = gain_margin; 1e-12 relative for the rounding of kv_eff/kv*), TV(u, trial 100)
// ≤ 2.5 × TV(exact feed-forward).
void expect_common_goals(const cfg::Scenario& s, const RigRun& r) {
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials)) << s.name;
  EXPECT_EQ(r.violations, 0) << s.name;
  EXPECT_EQ(r.breaches_from_2, 0) << s.name;
  EXPECT_LE(r.worst_gain_ratio, s.controller.sampled.gain_margin * (1 + 1e-12)) << s.name;
  ASSERT_GT(r.tv_exact, 0.0) << s.name;
  EXPECT_LE(r.tv_u_last / r.tv_exact, 2.5) << s.name;
}

bool same_sampled(const cfg::SampledRcilcGains& a, const cfg::SampledRcilcGains& b) {
  return a.kappa2 == b.kappa2 && a.position_ratio == b.position_ratio && a.beta == b.beta &&
         a.boundary_layer_mps == b.boundary_layer_mps && a.gain_margin == b.gain_margin &&
         a.learning_gain == b.learning_gain && a.q_sigma_s == b.q_sigma_s && a.lead_ticks == b.lead_ticks &&
         a.warm_start == b.warm_start && a.learning_gain_window_s == b.learning_gain_window_s &&
         a.switch_guard_s == b.switch_guard_s;
}

}  // namespace

// "Without retuning": the four files carry the same [controller.sampled] (model_valve_lag_s may
// differ: it is the MODEL's lag, and the model-error file states the model's 10 ms against the
// plant's 12 ms) and the same barrier errors kb1, kb2, κ1.
TEST(RigGoals, OneSetOfSampledSettingsOnEveryRigScenario) {
  const cfg::Scenario t = load("rig-realistic");
  for (const char* name : {"rig-realistic-10kg", "rig-realistic-noload", "rig-realistic-model-error"}) {
    const cfg::Scenario s = load(name);
    EXPECT_TRUE(same_sampled(s.controller.sampled, t.controller.sampled)) << name;
    EXPECT_EQ(s.controller.barrier.kb1_m, t.controller.barrier.kb1_m) << name;
    EXPECT_EQ(s.controller.barrier.kb2_mps, t.controller.barrier.kb2_mps) << name;
    EXPECT_EQ(s.controller.barrier.kappa1, t.controller.barrier.kappa1) << name;
    EXPECT_EQ(s.estimator.kind, t.estimator.kind) << name;
    EXPECT_EQ(s.estimator.fd_cutoff_Hz, t.estimator.fd_cutoff_Hz) << name;
  }
}

TEST(RigGoals, TargetScenarioPoint5mmByTrial5AndPoint15mmFrom20) {
  const cfg::Scenario s = load("rig-realistic");
  const RigRun r = run(s);
  expect_common_goals(s, r);
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials));
  EXPECT_LE(r.max_z1[4], 0.5e-3);
  EXPECT_LE(worst_from(r, 20), 0.15e-3);
}

// Fig. 9 loads with the same settings: ≤ 0.3 mm in trial 10 AND in every later trial (no late drift).
TEST(RigGoals, TenKgPoint3mmFromTrial10) {
  const cfg::Scenario s = load("rig-realistic-10kg");
  const RigRun r = run(s);
  expect_common_goals(s, r);
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials));
  EXPECT_LE(worst_from(r, 10), 0.3e-3);
}

TEST(RigGoals, NoLoadPoint3mmFromTrial10) {
  const cfg::Scenario s = load("rig-realistic-noload");
  const RigRun r = run(s);
  expect_common_goals(s, r);
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials));
  EXPECT_LE(worst_from(r, 10), 0.3e-3);
}

// Plant F −3 %, K +3 %, B +3 %, valve lag 12 ms against the model's 10 ms.
TEST(RigGoals, ModelErrorPoint3mmFromTrial20) {
  const cfg::Scenario s = load("rig-realistic-model-error");
  const RigRun r = run(s);
  expect_common_goals(s, r);
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials));
  EXPECT_LE(worst_from(r, 20), 0.3e-3);
}

// The same run with last session's learning (one c_max, no switch guard) drifts to > 1 mm around
// trial 20 (docs/control.md): the goal above is a property these settings earn, not a loose bound.
TEST(RigGoals, TenKgWithoutTheSwitchGuardDrifts) {
  cfg::Scenario s = load("rig-realistic-10kg");
  s.controller.sampled.switch_guard_s = 0.0;
  s.controller.sampled.learning_gain_window_s = -1.0;
  const RigRun r = run(s);
  ASSERT_EQ(r.max_z1.size(), static_cast<std::size_t>(kTrials));
  EXPECT_GT(worst_from(r, 10), 0.3e-3);
}
