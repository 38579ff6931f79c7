#include "pmilc/laws/factory.hpp"

#include <cmath>
#include <stdexcept>

#include "factory_parts.hpp"
#include "pmilc/core/discretize.hpp"
#include "pmilc/core/estimator.hpp"
#include "pmilc/core/pd_ilc.hpp"
#include "pmilc/core/rcilc_paper.hpp"

namespace pmilc::laws {

namespace detail {
core::DiscreteStateSpace<2> nominal_model(const config::Scenario& s) {
  const config::ModelSection m = s.controller_model();  // what the controller believes ([model])
  return core::nominal_discrete_model(m.params, m.P0_Pa, core::DampingBranch::inflation, s.controller.dt_s);
}
}  // namespace detail

namespace {
using detail::nominal_model;

[[noreturn]] void refuse(const config::Scenario& s, const std::string& key, const std::string& what) {
  throw config::ConfigError("config error: " + s.source_file + ": " + key + " = " +
                            std::string(core::to_string(s.controller.kind)) + ": " + what);
}

std::unique_ptr<core::VelocityEstimator> make_estimator_unchecked(const config::Scenario& s,
                                                                  const core::TrueStateSource* truth);

}  // namespace

std::unique_ptr<core::Controller> make_controller(const config::Scenario& s) {
  const std::size_t N = s.ticks_per_trial();
  const auto& c = s.controller;
  try {
    switch (c.kind) {
      case core::ControllerKind::rcilc_sampled: return detail::make_sampled_rcilc(s);
      case core::ControllerKind::rcilc_paper: {
        core::RcilcGains g;
        g.kb1 = c.barrier.kb1_m;
        g.kb2 = c.barrier.kb2_mps;
        g.kappa1 = c.barrier.kappa1;
        g.kappa2 = c.rcilc.kappa2;
        g.p = c.rcilc.p;
        g.q = c.rcilc.q;
        g.g_min = c.rcilc.g_min;
        g.alpha = c.rcilc.alpha;
        g.beta = c.rcilc.beta;
        g.u_ilc_bound = c.rcilc.u_ilc_bar_Pa;
        g.theta_bound = {c.rcilc.theta_bar1, c.rcilc.theta_bar2};
        const core::RcilcOptions o;  // defaults: the paper's (16)–(19) as printed
        return std::make_unique<core::RcilcController>(g, o, N);
      }
      case core::ControllerKind::pd_ilc:
        return std::make_unique<core::PdIlc>(N, core::PdIlcGains{c.pd_ilc.gamma_Pa_per_m, c.pd_ilc.upsilon_Pa_per_mps});
      case core::ControllerKind::inverse_ilc: return detail::make_inverse_ilc(s, N);
      case core::ControllerKind::noilc: return detail::make_noilc(s, N);
    }
  } catch (const std::invalid_argument& e) {
    refuse(s, "controller.kind", e.what());
  }
  refuse(s, "controller.kind", "unknown law");
}

std::unique_ptr<core::VelocityEstimator> make_estimator(const config::Scenario& s, const core::TrueStateSource* truth) {
  try {
    return make_estimator_unchecked(s, truth);
  } catch (const std::invalid_argument& e) {
    throw config::ConfigError("config error: " + s.source_file + ": estimator.kind = " +
                              std::string(config::to_string(s.estimator.kind)) + ": " + e.what());
  }
}

namespace {
std::unique_ptr<core::VelocityEstimator> make_estimator_unchecked(const config::Scenario& s,
                                                                  const core::TrueStateSource* truth) {
  switch (s.estimator.kind) {
    case config::EstimatorKind::plant_state:
      if (!truth) throw std::invalid_argument("the true plant state exists on the sim backend only (use finite-difference or kalman)");
      return std::make_unique<core::TruthEstimator>(*truth);
    case config::EstimatorKind::finite_difference:
      return std::make_unique<core::FilteredDifference>(s.controller.dt_s, s.estimator.fd_cutoff_Hz);
    case config::EstimatorKind::kalman: {
      core::KalmanNoise n;
      n.accel_var = s.estimator.kalman_accel_std_mps2 * s.estimator.kalman_accel_std_mps2;
      n.meas_var = s.estimator.kalman_position_std_m * s.estimator.kalman_position_std_m;
      return std::make_unique<core::SteadyStateKalman>(nominal_model(s), n);
    }
  }
  return nullptr;
}
}  // namespace

}  // namespace pmilc::laws
