// Norm-optimal ILC (NOILC), feedforward only. Trial i+1 minimises
//   J = ‖e_{i+1}‖² + ρ‖u_{i+1}‖² + λ‖u_{i+1} − u_i‖²   (ρ, λ in m²/Pa²: weights against ‖e‖² in m²)
// subject to the lifted prediction e_{i+1} ≈ e_i − G(u_{i+1} − u_i), which gives
//   u_{i+1} = u_i + Δ,  (GᵀG + (ρ+λ)I) Δ = Gᵀe_i − ρu_i.
// Since J_{i+1}(u_{i+1}) ≤ J_{i+1}(u_i), ‖e_{i+1}‖² + ρ‖u_{i+1}‖² ≤ ‖e_i‖² + ρ‖u_i‖²
// on the exact model (for ρ = 0: ‖e‖ non-increasing).
//
// State-space form (Amann–Owens–Rogers), exact, not an approximation: with the lifted model's
// realisation x[r+1] = A x + B Δ, ŷ[r] = Cd x + Dd Δ, x[0] = 0 (lifted_model.hpp), Δ minimises
//   Σ_r (ε[r] − ŷ[r])² + ρ(u[r] + Δ[r])² + λΔ[r]²,   ε = e_i lifted, u = u_i,
// whose normal equations are the ones above. Dynamic programming, V_r(x) = xᵀP_r x − 2s_rᵀx + c:
//   q_r = Dd² + ρ + λ + BᵀP_{r+1}B,  K_r = (Dd Cd + BᵀP_{r+1}A)/q_r,  Acl_r = A − B K_r,
//   P_r = CdᵀCd + AᵀP_{r+1}A − q_r K_rᵀK_r,  P_N = 0            (model only: at construction)
//   s_r = Acl_rᵀ s_{r+1} + w_r,  w_r = (Cd − Dd K_r)ᵀ ε[r] + ρ K_rᵀ u[r],  s_N = 0   (costate)
//   Δ[r] = −K_r x[r] + (Dd ε[r] − ρ u[r] + Bᵀ s_{r+1})/q_r,  x[r+1] = A x[r] + B Δ[r].
// The costate sweep runs backwards over all of ε, which is complete only at tick d−1 of trial
// i+1. It is split into blocks [t_b, t_{b+1}): s at a block start is
//   s_{t_b} = Σ_{j in b} Ψ_j w_j + Φ_b s_{t_{b+1}},  Ψ_j = Acl_{t_b}ᵀ⋯Acl_{j−1}ᵀ,  Φ_b = Ψ_{t_{b+1}},
// and Σ_{j in b} Ψ_j w_j is accumulated forward while trial i runs, each w_j as its ε[j]
// arrives (Ψ_j precomputed: N n² doubles). At the first tick of trial i+1: the d late samples,
// the recursion over the block starts and the inner sweep of block 0; during block b the inner
// sweep of block b+1, ⌈(size_{b+1} − 1)/size_b⌉ steps per tick. Block sizes 8, 16, 32, … up
// to L (a power of 2 ≥ 4√N: 256 at N = 2000), so the first tick does ≈ log₂(L/8) + N/L + 7
// steps of O(n²) (19 at N = 2000) and no tick more than 2. Per tick O(n²): ≈ 5n² + 8n
// multiply-adds. Construction O(N n³); no N×N matrix anywhere.
// Relative degree d ≥ 2: the late samples ε[N−d+1 …] are read at tick 0 of trial i+1, before
// they are measured (they hold the values of two trials back), as any causal NOILC must.
// A jump in k or a restored memory (set_has_previous_trial) rebuilds the sweep from the
// buffers (O(N n²), once); a restore of previous_trial_mutable() happens before a trial's first
// tick, never mid-trial. A held trial (stepped whole without end_trial: tripped, paused) does
// not: the next tick 0 costs what any tick 0 costs (restart_after_held_trial).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "pmilc/core/lifted_model.hpp"
#include "pmilc/core/noilc_riccati.hpp"

namespace pmilc::core {

class Noilc final : public FeedforwardIlcBase {
 public:
  Noilc(const LiftedModel& model, NoilcWeights w, PdFeedback feedback = {})
      : FeedforwardIlcBase(model.trial_length(), model.relative_degree(), 2, feedback, "NOILC"), weights_(w) {
    if (!std::isfinite(w.rho) || !std::isfinite(w.lambda) || w.rho < 0.0 || w.lambda < 0.0 || !(w.rho + w.lambda > 0.0))
      throw std::invalid_argument("NOILC: weights must be finite, ρ ≥ 0, λ ≥ 0 and ρ + λ > 0");
    const LiftedModel::Realisation r = model.realisation();
    nx_ = static_cast<std::size_t>(r.A.rows());  // any order ≥ 1 (LiftedModel's)
    rc_ = NoilcRiccati(r, w, n_, "NOILC");
    blocks();
    acc_prev_.assign(nb_ * nx_, 0.0);
    acc_cur_ = acc_prev_;
    late_at_ = static_cast<std::ptrdiff_t>((shift_ > 0 ? block_of_[n_ - shift_] : nb_) * nx_);
    late_base_.assign(acc_prev_.size() - static_cast<std::size_t>(late_at_), 0.0);
    s_.assign((n_ + 1) * nx_, 0.0);
    x_.assign(nx_, 0.0);
    scratch_.assign(nx_, 0.0);
    wv_.assign(nx_, 0.0);
  }
  [[nodiscard]] ControllerKind kind() const noexcept override { return ControllerKind::noilc; }
  [[nodiscard]] const NoilcWeights& weights() const noexcept { return weights_; }
  [[nodiscard]] std::size_t block_count() const noexcept { return nb_; }
  // O(n²) steps done so far (w accumulation, costate step, block start, Δ): lets tests count
  // the work of one tick instead of timing it.
  [[nodiscard]] std::uint64_t work_steps() const noexcept { return work_; }

 private:
  // Block starts t_b (sizes 8, 16, … L), block of each tick, steps per tick; Ψ_j and Φ_b.
  void blocks() {
    std::size_t L = 8;
    while (static_cast<double>(L) < 4.0 * std::sqrt(static_cast<double>(n_))) L *= 2;
    start_.clear();
    for (std::size_t t = 0, size = 8; t < n_; t += size, size = std::min(2 * size, L)) start_.push_back(t);
    nb_ = start_.size();
    start_.push_back(n_);
    block_of_.assign(n_, 0);
    steps_.assign(nb_, 0);
    for (std::size_t b = 0; b < nb_; ++b) {
      for (std::size_t j = start_[b]; j < start_[b + 1]; ++j) block_of_[j] = static_cast<std::uint32_t>(b);
      if (b + 1 < nb_) {
        const std::size_t next = start_[b + 2] - start_[b + 1] - 1, here = start_[b + 1] - start_[b];
        steps_[b] = (next + here - 1) / here;
      }
    }
    Psi_.assign(n_ * nx_ * nx_, 0.0);
    Phi_.assign(nb_ * nx_ * nx_, 0.0);
    const auto n = static_cast<Eigen::Index>(nx_);
    for (std::size_t b = 0; b < nb_; ++b) {
      Eigen::MatrixXd M = Eigen::MatrixXd::Identity(n, n);
      for (std::size_t j = start_[b]; j < start_[b + 1]; ++j) {
        store(Psi_, j, M);
        M = (M * acl(j).transpose()).eval();  // Ψ_{j+1} = Ψ_j Acl_jᵀ
      }
      store(Phi_, b, M);
      if (!M.allFinite()) throw std::invalid_argument("NOILC: block transition not finite");
    }
  }
  void store(std::vector<double>& v, std::size_t at, const Eigen::MatrixXd& M) const {
    for (std::size_t i = 0; i < nx_; ++i)
      for (std::size_t j = 0; j < nx_; ++j)
        v[(at * nx_ + i) * nx_ + j] = M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  }
  [[nodiscard]] Eigen::MatrixXd acl(std::size_t j) const {
    Eigen::MatrixXd M(static_cast<Eigen::Index>(nx_), static_cast<Eigen::Index>(nx_));
    for (std::size_t i = 0; i < nx_; ++i)
      for (std::size_t c = 0; c < nx_; ++c)
        M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c)) = rc_.Acl(j)[i * nx_ + c];
    return M;
  }

  // ---- per tick (allocation-free) ----
  // w_j = Ce_jᵀ ε + ρ K_jᵀ u.
  void w(std::size_t j, double eps_m, double u_Pa, double* v) const noexcept {
    const double ru = weights_.rho * u_Pa;
    const double *Ce = rc_.Ce(j), *K = rc_.K(j);
    for (std::size_t i = 0; i < nx_; ++i) v[i] = Ce[i] * eps_m + K[i] * ru;
  }
  // acc[block of j] += Ψ_j w_j.
  void accumulate(std::vector<double>& acc, std::size_t j, double eps_m, double u_Pa) noexcept {
    ++work_;
    double* v = wv_.data();
    w(j, eps_m, u_Pa, v);
    double* a = acc.data() + block_of_[j] * nx_;
    const double* M = Psi_.data() + j * nx_ * nx_;
    for (std::size_t i = 0; i < nx_; ++i) {
      double t = 0.0;
      for (std::size_t c = 0; c < nx_; ++c) t += M[i * nx_ + c] * v[c];
      a[i] += t;
    }
  }
  // s_j = Acl_jᵀ s_{j+1} + w_j on the previous trial's data.
  void sweep(std::size_t j) noexcept {
    ++work_;
    rc_.costate_step(j, lifted_previous(ch_e, j), memory_.previous(j, ch_u), s_.data() + (j + 1) * nx_,
                     s_.data() + j * nx_);
  }
  // Start of a learning trial: the late samples (or all of them), the block starts, block 0.
  void start_sweep(bool rebuild) noexcept {
    if (rebuild) {
      std::fill(acc_prev_.begin(), acc_prev_.end(), 0.0);
      for (std::size_t j = 0; j < n_ - shift_; ++j)
        accumulate(acc_prev_, j, lifted_previous(ch_e, j), memory_.previous(j, ch_u));
      prev_ok_ = true;  // complete now: a held trial keeps it (restart_after_held_trial)
    }
    std::copy(acc_prev_.begin() + late_at_, acc_prev_.end(), late_base_.begin());
    late_added_ = true;
    for (std::size_t j = n_ - shift_; j < n_; ++j)  // the late samples
      accumulate(acc_prev_, j, lifted_previous(ch_e, j), memory_.previous(j, ch_u));
    std::fill(s_.end() - static_cast<std::ptrdiff_t>(nx_), s_.end(), 0.0);  // s_N = 0
    for (std::size_t b = nb_; b-- > 0;) {
      const std::size_t e = start_[b + 1];
      const double* M = Phi_.data() + b * nx_ * nx_;
      ++work_;
      for (std::size_t i = 0; i < nx_; ++i) {
        double t = acc_prev_[b * nx_ + i];
        for (std::size_t c = 0; c < nx_; ++c) t += M[i * nx_ + c] * s_[e * nx_ + c];
        s_[start_[b] * nx_ + i] = t;
      }
    }
    for (std::size_t j = start_[1] - 1; j >= 1; --j) sweep(j);
    std::fill(x_.begin(), x_.end(), 0.0);
  }

  // Tick 0 after a held trial (tripped or paused: the daemon stepped a whole trial but did not
  // call end_trial). The previous-trial buffers are still the last learned trial's, and
  // acc_prev_ (their Σ Ψ_j w_j, complete if prev_ok_) depends on nothing else, so it stays
  // valid: this trial learns from the same trial as the held one did, and start_sweep(false)
  // restarts the costate from it as at any tick 0. Reset is only this trial's state: acc_cur_
  // (it summed the held trial), the share of the late samples in acc_prev_ (late_base_: they
  // are re-read from this trial's rows) and x (start_sweep). O(nb n).
  void restart_after_held_trial() noexcept {
    std::fill(acc_cur_.begin(), acc_cur_.end(), 0.0);
    if (late_added_) std::copy(late_base_.begin(), late_base_.end(), acc_prev_.begin() + late_at_);
    late_added_ = false;
    cur_ok_ = true;
    fresh_trial_ = true;
  }

  [[nodiscard]] double tick_input(std::size_t k) noexcept override {
    if (k == 0 && !fresh_trial_ && last_k_ + 1 == n_) restart_after_held_trial();
    const bool in_order = k == last_k_ + 1 || (k == 0 && fresh_trial_);
    if (!in_order) cur_ok_ = false;  // this trial's accumulation misses samples: rebuilt later
    fresh_trial_ = false;
    last_k_ = k;
    double u = memory_.previous(k, ch_u);
    if (has_previous_) {
      if (!in_order || k == 0) {
        start_sweep(!in_order || !prev_ok_);
        full_sweep_ = !in_order;
        if (full_sweep_) {  // a jump: the whole costate now, and x rolled forward to k
          for (std::size_t j = n_ - 1; j >= 1; --j)
            if (start_[block_of_[j]] != j) sweep(j);
          for (std::size_t r = 0; r < k; ++r) (void)delta(r);
        }
      }
      if (!full_sweep_) {  // during block b, steps_[b] steps of block b+1's inner sweep (from its top)
        const std::size_t b = block_of_[k];
        if (b + 1 < nb_) {
          const std::size_t done = (k - start_[b]) * steps_[b], top = start_[b + 2] - 1;
          for (std::size_t i = 0; i < steps_[b] && done + i < top - start_[b + 1]; ++i) sweep(top - done - i);
        }
      }
      u += delta(k);
    }
    // This trial's sample e[k] is ε[k − d]: accumulate w_{k−d} for the next trial.
    if (k >= shift_) {
      const std::size_t j = k - shift_;
      accumulate(acc_cur_, j, memory_.current(k, ch_e), j == k ? u : memory_.current(j, ch_u));
    }
    return u;
  }
  // Δ[r] and x ← x[r+1].
  double delta(std::size_t r) noexcept {
    ++work_;
    return rc_.delta_step(r, lifted_previous(ch_e, r), memory_.previous(r, ch_u), s_.data() + (r + 1) * nx_,
                          x_.data(), scratch_.data());
  }
  void trial_ended() noexcept override {
    acc_prev_.swap(acc_cur_);  // pointer swap, no copy
    late_added_ = false;
    std::fill(acc_cur_.begin(), acc_cur_.end(), 0.0);
    prev_ok_ = cur_ok_ && last_k_ + 1 == n_;
    cur_ok_ = true;
    fresh_trial_ = true;
  }
  void memory_restored() noexcept override { prev_ok_ = false; }

  NoilcWeights weights_;
  std::size_t nx_ = 0, nb_ = 1;
  std::vector<std::size_t> start_;         // block starts t_0 = 0 … t_nb = N
  std::vector<std::uint32_t> block_of_;    // block of each tick
  std::vector<std::size_t> steps_;         // inner-sweep steps per tick during block b
  NoilcRiccati rc_;                          // K_r, Ce_r, Acl_r, 1/q_r and the two sweep steps
  std::vector<double> Psi_, Phi_;            // Ψ_j per tick, Φ_b per block (n×n, row-major)
  std::vector<double> acc_prev_, acc_cur_;   // Σ Ψ_j w_j per block: the trial learnt from, this trial
  std::vector<double> s_;                    // costate s_0 … s_N of the trial learnt from
  std::vector<double> late_base_;            // acc_prev_ from late_at_ before the late samples
  std::ptrdiff_t late_at_ = 0;               // first entry of the blocks holding ε[N−d …]
  std::vector<double> x_, scratch_, wv_;     // state of the Δ recursion, its next value, w_j (n each)
  std::size_t last_k_ = 0;
  std::uint64_t work_ = 0;                   // O(n²) steps done (work_steps())
  bool fresh_trial_ = true, prev_ok_ = false, cur_ok_ = true, full_sweep_ = false, late_added_ = false;
};

}  // namespace pmilc::core
