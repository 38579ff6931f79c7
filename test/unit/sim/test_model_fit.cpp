// The shared parameter estimator (core/model_fit.hpp) on simulated muscles (sim backend: friction,
// 0.01 mm quantisation, 0.02 mm noise, 1 tick sensor delay) driven by the identification
// experiment (core/excitation.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "identify_run.hpp"

namespace pc = pmilc::core;
namespace pt = pmilc::test;

namespace {
void print(const char* name, const pc::AffineFit& f, const pc::AffineInPressure& truth) {
  std::printf("%-18s slope %.6g ± %.2g (true %.6g)  offset %.6g ± %.2g (true %.6g)  span [%.4g, %.4g] Pa  rel.err %.3g%%  %s\n",
              name, f.slope.value, f.slope.stderr_, truth.slope, f.offset.value, f.offset.stderr_, truth.offset, f.P_lo_Pa,
              f.P_hi_Pa, 100 * pt::affine_rel_error(f, truth), f.identified ? "identified" : "NOT identified");
}
}  // namespace

TEST(ModelFit, Explore) {
  const pt::Muscle m{1.0, 1.0, 1.0, 0.01, 49.0};
  auto ss = pt::muscle_settings(m, 3);
  if (std::getenv("NONOISE")) { ss.sensor.noise_std_m = 0; ss.sensor.quantisation_m = 0; }
  const pt::Recording r = pt::run_excitation(ss, pt::excitation_for(0.05, 0.1));
  std::printf("ticks %zu  max|x1| %.4f  max|x2| %.4f\n", r.x_m.size(), r.max_abs_x1, r.max_abs_x2);
  const auto t0 = std::chrono::steady_clock::now();
  const pc::ModelFitResult f = pc::fit_model(pt::fit_data(r, ss));
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const pc::PhysicalParams tr = pt::muscle_params(m);
  print("force", f.force, tr.force);
  print("spring_low", f.spring_low, tr.spring_low);
  print("spring_high", f.spring_high, tr.spring_high);
  print("damping_inflation", f.damping_inflation, tr.damping_inflation);
  print("damping_deflation", f.damping_deflation, tr.damping_deflation);
  std::printf("lag %.5f [%.5f, %.5f] %d; switch %.6g [%.6g, %.6g] %d; x0 %.6f ± %.2g (true %.6f)\n", f.lag_s.value,
              f.lag_s.lo, f.lag_s.hi, f.lag_s.identified, f.switch_pressure_Pa.value, f.switch_pressure_Pa.lo,
              f.switch_pressure_Pa.hi, f.switch_pressure_Pa.identified, f.x0_m.value, f.x0_m.stderr_,
              tr.equilibrium_contraction(1.8e5));
  std::printf("residual fit %.4g Ns held %.4g Ns, held output rms %.4g m max %.4g m (%zu/%zu windows); %s; %.2f s\n",
              f.residual.fit_rms_Ns, f.residual.heldback_rms_Ns, f.residual.heldback_rms_m, f.residual.heldback_max_m,
              f.residual.fit_windows, f.residual.heldback_windows, f.error().c_str(), secs);
}

