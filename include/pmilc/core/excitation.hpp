// The identification experiment's valve command (issue 15 item 2): one ≤ 90 s run that excites
// what model_fit.hpp needs, inside the constraints.
//   1. hold P0;
//   2. ramp up to P_max (high spring branch, inflation), ramp down to P_min (deflation, through
//      the spring switch into the low branch), ramp up on the low branch to just below the
//      prior switch pressure, then step up to P0: crossing the switch upwards from there moves x by
//      a few mm only (dwelling just below the switch would put the muscle at the top of the
//      low branch, and the crossing would then drop x by ≈ 27 mm at a speed near ks2);
//   3. three dynamic segments (steps + a multisine, both damping directions, fast enough for
//      the valve lag) at levels inside the pressure range the ramps showed to be safe;
//   4. back to P0, hold.
// Safety inside the generator (the supervisor stays armed besides): a ramp stops where |x|
// reaches the position guard, and pauses while |x2| exceeds the velocity guard; a dynamic
// segment that reaches the position guard ends early. Never outside [P_min, P_max].
// Construction allocates nothing; command() is noexcept and allocation-free (RT thread).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace pmilc::core {

struct ExcitationSettings {
  double dt_s = 1e-3;
  double P0_Pa = 1.8e5;
  double P_min_Pa = 1.0e5;        // lowest command [Pa]
  double P_max_Pa = 6e5;          // highest command [Pa] (the valve range minus a margin)
  double switch_prior_Pa = 1.75528e5;  // the model's spring switch (44): where the low-branch ramp stops
  double x_guard_hi_m = 0.04;     // ramps turn back at x ≥ this [m] (e.g. 0.8·ks1)
  double x_guard_lo_m = -0.025;   // … and at x ≤ this (above the end stop: −0.7·x0 of the model)
  double v_guard_mps = 0.05;      // ramps pause while |x2| > this [m/s] (e.g. 0.5·ks2)
  double ramp_rate_Pa_per_s = 5e4;
  double low_ramp_rate_Pa_per_s = 1e4;  // on the low spring branch (its static map is steep)
  int low_ramps = 3;              // up, down, up between P_min and just below the switch
  double hold_s = 1.0;
  double segment_s = 15.0;        // each dynamic segment
  double amplitude_Pa = 4e4;      // peak of steps + multisine around a level
  double max_total_s = 88.0;      // the run heads back to P0 in time to end by then (issue 15: ≤ 90 s)
};

class Excitation {
 public:
  enum class Phase { hold_start, ramp_up, ramp_down, ramp_low, to_level, segment, to_P0, hold_end, done };
  static constexpr int kLevels = 3;

  explicit Excitation(const ExcitationSettings& s) noexcept : s_(s), P_(s.P0_Pa) {}

  // The command of this tick from the measured position x1 [m] and velocity x2 [m/s].
  [[nodiscard]] double command(double x1_m, double x2_mps) noexcept {
    const double step = s_.ramp_rate_Pa_per_s * s_.dt_s;
    const bool slow = !(std::abs(x2_mps) > s_.v_guard_mps);  // NaN speed: pause too
    t_phase_ += s_.dt_s;
    t_total_ += s_.dt_s;
    if (phase_ < Phase::to_P0 && phase_ != Phase::hold_start &&
        t_total_ + std::abs(P_ - s_.P0_Pa) / s_.ramp_rate_Pa_per_s + s_.hold_s + 0.5 >= s_.max_total_s)
      next(Phase::to_P0);
    switch (phase_) {
      case Phase::hold_start:
        P_ = s_.P0_Pa;
        if (t_phase_ >= s_.hold_s) next(Phase::ramp_up);
        break;
      case Phase::ramp_up:
        if (slow) P_ = std::min(P_ + step, s_.P_max_Pa);
        if (P_ >= s_.P_max_Pa || x1_m >= s_.x_guard_hi_m) { hi_reached_ = P_; next(Phase::ramp_down); }
        break;
      case Phase::ramp_down:
        if (slow) P_ = std::max(P_ - step, s_.P_min_Pa);
        if (P_ <= s_.P_min_Pa || x1_m <= s_.x_guard_lo_m) { lo_reached_ = P_; next(Phase::ramp_low); }
        break;
      case Phase::ramp_low: {
        const double top = std::max(lo_reached_, std::min(s_.switch_prior_Pa - 0.5 * s_.amplitude_Pa, s_.P0_Pa));
        const double low_step = s_.low_ramp_rate_Pa_per_s * s_.dt_s;
        const bool up = low_ramp_ % 2 == 0;
        if (slow) P_ = up ? std::min(P_ + low_step, top) : std::max(P_ - low_step, lo_reached_);
        const bool turn = up ? (P_ >= top || x1_m >= s_.x_guard_hi_m) : (P_ <= lo_reached_ || x1_m <= s_.x_guard_lo_m);
        if (turn && ++low_ramp_ >= s_.low_ramps) { P_ = s_.P0_Pa; level_ = 0; next(Phase::to_level); }
        break;
      }
      case Phase::to_level: {
        const double target = level(level_);
        if (slow) P_ = P_ < target ? std::min(P_ + step, target) : std::max(P_ - step, target);
        if (P_ == target) { base_ = target; next(Phase::segment); }
        break;
      }
      case Phase::segment: {
        P_ = std::clamp(base_ + dynamic(t_phase_), s_.P_min_Pa, s_.P_max_Pa);
        if (t_phase_ >= s_.segment_s || x1_m >= s_.x_guard_hi_m || x1_m <= s_.x_guard_lo_m) {
          P_ = base_;
          if (++level_ < kLevels) next(Phase::to_level);
          else next(Phase::to_P0);
        }
        break;
      }
      case Phase::to_P0:
        if (slow) P_ = P_ < s_.P0_Pa ? std::min(P_ + step, s_.P0_Pa) : std::max(P_ - step, s_.P0_Pa);
        if (P_ == s_.P0_Pa) next(Phase::hold_end);
        break;
      case Phase::hold_end:
        P_ = s_.P0_Pa;
        if (t_phase_ >= s_.hold_s) next(Phase::done);
        break;
      case Phase::done: P_ = s_.P0_Pa; break;
    }
    return P_;
  }

  [[nodiscard]] bool done() const noexcept { return phase_ == Phase::done; }
  [[nodiscard]] Phase phase() const noexcept { return phase_; }
  [[nodiscard]] double elapsed_s() const noexcept { return t_total_; }
  // Upper bound of the run's length for these settings (ramps at full rate, no pauses) [s].
  [[nodiscard]] static double nominal_length_s(const ExcitationSettings& s) noexcept {
    const double r = s.ramp_rate_Pa_per_s, span = s.P_max_Pa - s.P_min_Pa;
    return 2 * s.hold_s + (s.P_max_Pa - s.P0_Pa) / r + span / r + (s.switch_prior_Pa - s.P_min_Pa) / r +
           kLevels * s.segment_s + span / r + span / r;
  }

 private:
  void next(Phase p) noexcept {
    phase_ = p;
    t_phase_ = 0.0;
  }
  // Levels inside the range the ramps reached, an amplitude away from its ends.
  [[nodiscard]] double level(int i) const noexcept {
    static constexpr double kFrac[kLevels] = {0.15, 0.5, 0.85};
    const double lo = std::max(lo_reached_, s_.P0_Pa) + s_.amplitude_Pa, hi = hi_reached_ - s_.amplitude_Pa;
    return hi > lo ? lo + kFrac[i] * (hi - lo) : 0.5 * (lo + hi);
  }
  // Steps (±A/2, 1 s each) plus a multisine of peak ≤ A/2 (0.4 … 8.9 Hz).
  [[nodiscard]] double dynamic(double t) const noexcept {
    static constexpr double kPi = 3.14159265358979323846;
    static constexpr double kHz[5] = {0.4, 1.1, 2.3, 4.7, 8.9};
    const double sq = std::fmod(t, 2.0) < 1.0 ? 0.5 : -0.5;
    double ms = 0.0;
    for (int j = 0; j < 5; ++j) ms += std::sin(2 * kPi * kHz[j] * t + kPi * j * j / 5.0);  // Schroeder-like phases
    return s_.amplitude_Pa * (sq + 0.1 * ms);
  }

  ExcitationSettings s_;
  Phase phase_ = Phase::hold_start;
  double P_;
  double t_phase_ = 0.0, t_total_ = 0.0;
  double hi_reached_ = 0.0, lo_reached_ = 0.0, base_ = 0.0;
  int level_ = 0;
  int low_ramp_ = 0;
};

}  // namespace pmilc::core
