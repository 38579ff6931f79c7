// Lifted (supervector) model of a discrete SISO system over one trial of N ticks,
// and the trial-indexing convention shared by the lifted ILC laws (46), (47), NOILC.
//
// Convention (relative-degree shift). Markov parameters h_0 = D, h_j = C A^{j−1} B.
// The relative degree d is the index of the first one that is nonzero, |h_j| >
// rel_tol·max_m |h_m| (j ≤ order: by Cayley–Hamilton, if h_0..h_n all vanish the
// transfer function is zero and the system cannot be inverted). The lifted map is
//   y = G u + F x(0),  u = [u[0] … u[N−1]],  y = [y[d] … y[N−1+d]],
//   G(r, c) = h_{d+r−c} (r ≥ c), lower-triangular Toeplitz with h_d ≠ 0 on the
//   diagonal ⇒ invertible;  F(r, :) = C A^{r+d}  (free response from x(0)).
// For the ZOH PM model D = 0 and CB ≠ 0: d = 1, u[k] first moves y[k+1].
//
// With the alignment condition (Assumption 3) trials run back to back, so the
// samples y_i[N … N−1+d] of trial i are the samples y_{i+1}[0 … d−1] measured at
// the start of trial i+1: the laws read them from the current trial's memory.
// The same map as a state-space recursion (realisation()): x[r+1] = A x[r] + B u[r],
// y[r+d] = Cd x[r] + Dd u[r], x[0] = 0, with Cd = C A^d = F(0, :) and Dd = h_d, since
// Cd A^{m−1} B = C A^{d+m−1} B = h_{d+m}. The O(n²)-per-tick laws (inverse ILC, NOILC) use it.
// Construction allocates; nothing here is called per tick except the helpers of
// FeedforwardIlcBase, which are allocation-free.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include "pmilc/core/controller.hpp"
#include "pmilc/core/state_space.hpp"

namespace pmilc::core {

class LiftedModel {
 public:
  LiftedModel() = default;

  template <int Nx>
  LiftedModel(const DiscreteStateSpace<Nx>& m, std::size_t trial_length, double rel_tol = 1e-10)
      : n_(trial_length), dt_s_(m.dt_s) {
    build(m.A, m.B, m.C, m.D, rel_tol);
  }
  // Any order, known at run time (the batch laws of ilc/batch_ilc.hpp).
  LiftedModel(const DiscreteLti& m, std::size_t trial_length, double rel_tol = 1e-10)
      : n_(trial_length), dt_s_(m.dt_s) {
    if (!m.consistent())
      throw std::invalid_argument("lifted model: A must be n × n and B, C of length n (n ≥ 1)");
    build(m.A, m.B, m.C, m.D, rel_tol);
  }

  [[nodiscard]] std::size_t trial_length() const noexcept { return n_; }
  // d: u[k] first affects y[k+d].
  [[nodiscard]] std::size_t relative_degree() const noexcept { return d_; }
  [[nodiscard]] double dt_s() const noexcept { return dt_s_; }
  // First column of G: h_d, h_{d+1}, …, h_{d+N−1}.
  [[nodiscard]] const Eigen::VectorXd& markov() const noexcept { return markov_; }
  // F: N × order, row r = C A^{r+d}.
  [[nodiscard]] const Eigen::MatrixXd& free_response_matrix() const noexcept { return free_; }
  // The lifted map as a recursion (see the top of this file); order n = A.rows().
  struct Realisation {
    Eigen::MatrixXd A;      // n × n
    Eigen::VectorXd B;      // n
    Eigen::RowVectorXd Cd;  // C A^d (n)
    double Dd = 0.0;        // h_d
  };
  [[nodiscard]] Realisation realisation() const { return Realisation{A_, B_, free_.row(0), markov_(0)}; }

  [[nodiscard]] Eigen::MatrixXd dense() const {
    const auto N = static_cast<Eigen::Index>(n_);
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(N, N);
    for (Eigen::Index c = 0; c < N; ++c) G.col(c).tail(N - c) = markov_.head(N - c);
    return G;
  }
  // GᵀG [N×N] in O(N²) (a dense product is O(N³)): G is lower-triangular Toeplitz, so
  // (GᵀG)(i, j) = Σ_{r ≥ max(i,j)} h[r−i]·h[r−j] = (GᵀG)(i+1, j+1) + h[N−1−i]·h[N−1−j]: the
  // same terms as the direct sum, accumulated from r = N−1 down (test_noilc checks it).
  [[nodiscard]] Eigen::MatrixXd gram() const {
    const auto N = static_cast<Eigen::Index>(n_);
    Eigen::MatrixXd T(N, N);
    for (Eigen::Index j = 0; j < N; ++j) T(N - 1, j) = markov_(0) * markov_(N - 1 - j);
    for (Eigen::Index i = N - 2; i >= 0; --i) {
      T(i, N - 1) = markov_(N - 1 - i) * markov_(0);
      for (Eigen::Index j = 0; j < N - 1; ++j) T(i, j) = T(i + 1, j + 1) + markov_(N - 1 - i) * markov_(N - 1 - j);
    }
    return T;
  }
  // G·u by causal convolution, O(N²).
  [[nodiscard]] Eigen::VectorXd apply(const Eigen::VectorXd& u) const {
    check_length(u.size(), "apply: u");
    const auto N = static_cast<Eigen::Index>(n_);
    Eigen::VectorXd y = Eigen::VectorXd::Zero(N);
    for (Eigen::Index r = 0; r < N; ++r) y(r) = markov_.head(r + 1).reverse().dot(u.head(r + 1));
    return y;
  }
  [[nodiscard]] Eigen::VectorXd free_response(const Eigen::VectorXd& x0) const {
    if (x0.size() != free_.cols()) throw std::invalid_argument("free_response: x0 has the wrong order");
    return free_ * x0;
  }
  // First column of G⁻¹ (also lower-triangular Toeplitz), by forward substitution.
  // It decays only if the sampled zeros lie inside the unit circle (minimum phase).
  [[nodiscard]] Eigen::VectorXd inverse_markov() const {
    const auto N = static_cast<Eigen::Index>(n_);
    Eigen::VectorXd g(N);
    g(0) = 1.0 / markov_(0);
    for (Eigen::Index n = 1; n < N; ++n)
      g(n) = -markov_.segment(1, n).dot(g.head(n).reverse()) / markov_(0);
    return g;
  }

 private:
  // The constructors' work, on fixed-size (DiscreteStateSpace<Nx>: the daemon's, unchanged
  // arithmetic) or dynamic (DiscreteLti) matrices.
  template <typename MA, typename MB, typename MC>
  void build(const MA& A, const MB& B, const MC& C, double D, double rel_tol) {
    if (n_ < 2) throw std::invalid_argument("lifted model: trial length N must be ≥ 2 ticks");
    if (!(rel_tol > 0.0 && rel_tol < 1.0)) throw std::invalid_argument("lifted model: rel_tol must be in (0, 1)");
    if (!A.allFinite() || !B.allFinite() || !C.allFinite() || !std::isfinite(D))
      throw std::invalid_argument("lifted model: the discrete model has non-finite entries");
    const auto N = static_cast<Eigen::Index>(n_);
    const Eigen::Index nx = A.rows();
    const Eigen::Index total = N + nx + 1;  // h_0 … h_{N+n}: enough for any d ≤ n
    Eigen::VectorXd h(total);
    h(0) = D;
    typename MB::PlainObject v = B;  // A^{j−1} B
    for (Eigen::Index j = 1; j < total; ++j) {
      h(j) = C.dot(v);
      v = A * v;
    }
    if (!h.allFinite()) throw std::invalid_argument("lifted model: Markov parameters overflow (unstable A over N ticks?)");
    const double scale = h.cwiseAbs().maxCoeff();
    Eigen::Index d = -1;
    for (Eigen::Index j = 0; j <= nx; ++j)
      if (std::abs(h(j)) > rel_tol * scale) {
        d = j;
        break;
      }
    if (scale == 0.0 || d < 0)
      throw std::invalid_argument("lifted model: all Markov parameters are zero (no input reaches the output)");
    d_ = static_cast<std::size_t>(d);
    markov_ = h.segment(d, N);
    A_ = A;
    B_ = B;
    free_ = Eigen::MatrixXd(N, nx);
    typename MC::PlainObject row = C;
    for (Eigen::Index j = 0; j < d; ++j) row = row * A;
    for (Eigen::Index r = 0; r < N; ++r) {
      free_.row(r) = row;
      row = row * A;
    }
  }
  void check_length(Eigen::Index len, const char* what) const {
    if (len != static_cast<Eigen::Index>(n_))
      throw std::invalid_argument(std::string("lifted model ") + what + " must have N = " + std::to_string(n_) +
                                  " samples");
  }
  std::size_t n_ = 0;
  std::size_t d_ = 0;
  double dt_s_ = 0.0;
  Eigen::VectorXd markov_;
  Eigen::MatrixXd free_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd B_;
};

// ---- shared by the feedforward lifted ILC laws (pd_ilc, inverse_ilc, noilc) ----

// Which error the learning term acts on. The paper defines z = x − x_r and prints
// (46)/(47) as u_i = u_{i−1} + Γ z_{i−1} + …; with a positive input gain that
// pushes the output away from the reference and diverges. The default learns on
// e = x_r − x (equivalently u_i = u_{i−1} − Γ z_{i−1}); paper_printed reproduces
// the printed sign for comparison studies.
enum class LearningSign { error, paper_printed };

// Optional PD feedback added to the feedforward (off by default, as in the paper):
// u_fb = kp·e + kd·ė. With it on, inverse/NOILC must be given the closed-loop model.
struct PdFeedback {
  bool enabled = false;
  double kp_Pa_per_m = 0.0;
  double kd_Pa_per_mps = 0.0;
};

// Memory channels: 0 "u_ilc" (the learned feedforward u_i[k] [Pa]), 1 "e" (x_r1 − x1 at
// tick k [m]), 2 "edot" (x_r2 − x2 [m/s], PD-ILC only). Row k holds tick k of a trial.
class FeedforwardIlcBase : public Controller {
 public:
  static constexpr std::size_t ch_u = 0, ch_e = 1, ch_edot = 2;

  void step(const TickInput& in, TickOutput& out) noexcept final {
    const std::size_t k = in.k % n_;  // phase index taken modulo N (never out of range)
    const double e = in.ref.x1 - in.x.x1;
    const double edot = in.ref.x2 - in.x.x2;
    const bool ok = std::isfinite(e) && std::isfinite(edot);
    // A non-finite sample must not poison the learned buffers: record no error.
    memory_.current(k, ch_e) = ok ? e : 0.0;
    if (channels_ > ch_edot) memory_.current(k, ch_edot) = ok ? edot : 0.0;
    const double u_ilc = tick_input(k);
    memory_.current(k, ch_u) = u_ilc;
    const double u_fb = (feedback_.enabled && ok) ? feedback_.kp_Pa_per_m * e + feedback_.kd_Pa_per_mps * edot : 0.0;
    out = TickOutput{};
    out.u_ilc = u_ilc;
    out.u_robust = u_fb;  // the feedback part (0 unless PdFeedback is on)
    out.u = u_ilc + u_fb;
    out.z1 = -e;          // z1 = x1 − x_r1 (NaN here if the measurement was)
    out.z1dot = -edot;
  }
  void end_trial() noexcept final {
    memory_.swap_trials();
    has_previous_ = true;
    trial_ended();
  }
  [[nodiscard]] LearningMemory& memory() noexcept final { return memory_; }
  [[nodiscard]] const LearningMemory& memory() const noexcept final { return memory_; }
  [[nodiscard]] std::size_t channel_count() const noexcept final { return channels_; }
  [[nodiscard]] std::string_view channel_name(std::size_t ch) const noexcept final {
    static constexpr std::array<std::string_view, 3> names{"u_ilc", "e", "edot"};
    return ch < channels_ ? names[ch] : std::string_view{};
  }
  // False until the first end_trial(): the first trial plays the stored u_ilc
  // (zero at cold start) without learning, since no previous error exists. After
  // restoring memory from a snapshot, set it true to learn from the restored trial.
  [[nodiscard]] bool has_previous_trial() const noexcept { return has_previous_; }
  // A law with running state (NOILC) rebuilds it from memory before the next trial.
  void set_has_previous_trial(bool v) noexcept {
    has_previous_ = v;
    memory_restored();
  }
  [[nodiscard]] std::size_t trial_length() const noexcept { return n_; }
  [[nodiscard]] std::size_t shift() const noexcept { return shift_; }

 protected:
  FeedforwardIlcBase(std::size_t trial_length, std::size_t shift, std::size_t channels, PdFeedback fb,
                     const char* who)
      : n_(trial_length), shift_(shift), channels_(channels), feedback_(fb), memory_(trial_length, channels) {
    if (trial_length < 2) throw std::invalid_argument(std::string(who) + ": trial length N must be ≥ 2 ticks");
    if (shift >= trial_length)
      throw std::invalid_argument(std::string(who) + ": relative-degree shift must be < N");
    if (fb.enabled && !(std::isfinite(fb.kp_Pa_per_m) && std::isfinite(fb.kd_Pa_per_mps)))
      throw std::invalid_argument(std::string(who) + ": feedback gains must be finite");
  }
  // u_i[k] from the previous trial (called only when has_previous_trial()): the row of a
  // stateless law (PD-ILC). Default: the stored input, no learning.
  [[nodiscard]] virtual double learned_input(std::size_t k) const noexcept { return memory_.previous(k, ch_u); }
  // u_i[k] at tick k, called every tick after e (and edot) of tick k are recorded. Laws with a
  // recursion over the trial (inverse ILC, NOILC) override it and keep their state in order.
  [[nodiscard]] virtual double tick_input(std::size_t k) noexcept {
    return has_previous_ ? learned_input(k) : memory_.previous(k, ch_u);
  }
  virtual void trial_ended() noexcept {}      // after the swap in end_trial()
  virtual void memory_restored() noexcept {}  // after set_has_previous_trial()

  // Lifted error sample r (0..N−1) of the previous trial on channel ch: tick r + shift,
  // which for r + shift ≥ N was measured at the start of this trial (alignment).
  [[nodiscard]] double lifted_previous(std::size_t ch, std::size_t r) const noexcept {
    const std::size_t t = r + shift_;
    return t < n_ ? memory_.previous(t, ch) : memory_.current(t - n_, ch);
  }

  std::size_t n_;
  std::size_t shift_;
  std::size_t channels_;
  PdFeedback feedback_;
  LearningMemory memory_;
  bool has_previous_ = false;
};

}  // namespace pmilc::core
