#include "pmilc/daemon/identify_mode.hpp"

#include "pmilc/identify/identification_law.hpp"
#include "pmilc/study/feasibility.hpp"

namespace pmilc::daemon {

void prepare_identification(DaemonConfig& c) {
  c.supervisor.tracking_error_max_m = 0.0;  // 0 disables (supervisor.hpp); the excitation has its own guards
  c.telemetry.decimation = 1;
  c.daemon.trials = identify::identification_trials(c.scenario);
  c.daemon.table = false;
}

std::unique_ptr<core::Controller> make_identification_law(const DaemonConfig& c) {
  return identify::make_identification_law(c.scenario);
}

bool identification_done(const core::Controller& law) noexcept {
  const auto* l = dynamic_cast<const identify::IdentificationLaw*>(&law);
  return l != nullptr && l->done();
}

int print_identification_summary(std::FILE* out, std::FILE* err, const core::Controller& law, std::uint64_t trips,
                                 std::uint64_t ticks) {
  const auto* l = dynamic_cast<const identify::IdentificationLaw*>(&law);
  const bool done = l != nullptr && l->done();
  std::fprintf(out, "pmilcd --identify: %s after %.1f s (%llu ticks), trips %llu; learned buffers untouched\n",
               done ? "experiment complete" : "experiment NOT complete", l ? l->elapsed_s() : 0.0,
               static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(trips));
  std::fflush(out);
  if (done && trips == 0) return 0;
  std::fprintf(err, "pmilcd --identify: the experiment %s; the log holds what ran (pmilc-identify names what it lacks)\n",
               trips > 0 ? "was stopped by a supervisor trip" : "was stopped before its end");
  return 1;
}

std::string feasibility_refusal(const config::Scenario& s) {
  return study::refusal(s, study::assess(s));
}

}  // namespace pmilc::daemon
