// Learning next to a spring-branch switch of (44) without moving the switch (docs/control.md,
// "Learning across the switches"). K(P) of (44) jumps by ≈ 2649 N/m at the threshold P_th: where
// the learned feed-forward crosses P_th earlier or later, the spring force steps by ≈ 100 N — the
// plant's response to a pressure change that moves the crossing has the opposite sign of its
// input gain, and an ILC update there diverges. The product law kept learning off for ±50 ms
// around each switch, so under model error the input there stayed the model's and the error it
// caused was never learned. Instead the learned feed-forward P_ff = P0 + u_ilc may change
// everywhere but stays on the side of P_th the warm start (the model inverse + τ̂·dP/dt) is on at
// that phase, by a margin: the crossings stay where the model puts them and the wrong-sign mode is
// never excited, while the pressure level on each side is learned. The margin at a phase is at most
// the warm start's own distance from P_th there, so the clamp never moves the warm start itself: with
// 10 kg it hovers 2 kPa above P_th for ~40 ms before the high→low switch, and a fixed 2 kPa margin
// pushed it off the model's exact input there (0.10 mm on the nominal plant; 0.019 mm with this rule,
// guard 20 ms before / 10 ms after the switches).
// (Keeping the full margin on the half of a side's stretch that follows a switch was measured worse:
// 10 kg nominal 0.195 mm — the exact input stays within 2 kPa of P_th for ~30 ms after it.)
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pmilc::core {

class BranchSideClamp {
 public:
  BranchSideClamp() = default;
  // P_ff: the warm-start feed-forward pressure per tick [Pa]; threshold: P_th of (44) [Pa];
  // margin ≥ 0: how far from P_th the learned feed-forward stays on its side [Pa].
  // hold_ticks: for this many ticks from each crossing of the warm start on, the whole command (feed-forward
  // plus feedback) is kept on the side too (hold(k)): see SampledRcilcSettings::switch_command_hold_s.
  BranchSideClamp(const std::vector<double>& P_ff_Pa, double threshold_Pa, double margin_Pa, std::size_t hold_ticks = 0)
      : high_(P_ff_Pa.size()), hold_(P_ff_Pa.size(), 0), bound_(P_ff_Pa.size()) {
    for (std::size_t k = 0; k < P_ff_Pa.size(); ++k) {
      high_[k] = P_ff_Pa[k] > threshold_Pa ? 1 : 0;
      const double m = std::min(margin_Pa, std::abs(P_ff_Pa[k] - threshold_Pa));  // ≤ the warm start's distance
      bound_[k] = high_[k] ? threshold_Pa + m : threshold_Pa - m;
    }
    const std::size_t N = high_.size();
    for (const std::size_t sw : switches())
      if (high_[sw])  // entries into the high-K branch only (docs/control.md, "Session 7")
        for (std::size_t j = 0; j < std::min(hold_ticks, N); ++j) hold_[(sw + j) % N] = 1;
  }
  // Whether the whole command of phase k is kept on its side (the first hold_ticks after a crossing).
  [[nodiscard]] bool hold(std::size_t k) const noexcept { return hold_[k] != 0; }
  // The feed-forward pressure of phase k kept on its side [Pa] (the same value if it already is).
  [[nodiscard]] double clamp(std::size_t k, double P_ff_Pa) const noexcept {
    return high_[k] ? std::max(P_ff_Pa, bound_[k]) : std::min(P_ff_Pa, bound_[k]);
  }
  // The bound of phase k: P_th ± min(margin, |P_ff,0 − P_th|) [Pa].
  [[nodiscard]] double bound(std::size_t k) const noexcept { return bound_[k]; }
  // Ticks k where the side differs from that of tick k − 1 (periodic): the crossings it keeps.
  [[nodiscard]] std::vector<std::size_t> switches() const {
    std::vector<std::size_t> out;
    const std::size_t N = high_.size();
    for (std::size_t k = 0; k < N; ++k)
      if (high_[k] != high_[(k + N - 1) % N]) out.push_back(k);
    return out;
  }
  [[nodiscard]] bool high_side(std::size_t k) const noexcept { return high_[k] != 0; }

 private:
  std::vector<std::uint8_t> high_;
  std::vector<std::uint8_t> hold_;  // 1: the command too is kept on the side at this phase
  std::vector<double> bound_;  // per phase [Pa]
};

}  // namespace pmilc::core
