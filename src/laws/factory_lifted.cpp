// make_controller's lifted-model laws, inverse ILC (47) and NOILC, in their own translation unit
// (compiled in parallel with the rest of the factory; see factory_sampled_rcilc.cpp).
#include "factory_parts.hpp"
#include "pmilc/core/inverse_ilc.hpp"
#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc.hpp"

namespace pmilc::laws::detail {

std::unique_ptr<core::Controller> make_inverse_ilc(const config::Scenario& s, std::size_t N) {
  core::InverseIlcOptions o;
  o.Psi = s.controller.inverse_ilc.psi;
  return std::make_unique<core::InverseIlc>(core::LiftedModel(nominal_model(s), N), o);
}

std::unique_ptr<core::Controller> make_noilc(const config::Scenario& s, std::size_t N) {
  return std::make_unique<core::Noilc>(core::LiftedModel(nominal_model(s), N),
                                       core::NoilcWeights{s.controller.noilc.rho, s.controller.noilc.lambda});
}

}  // namespace pmilc::laws::detail
