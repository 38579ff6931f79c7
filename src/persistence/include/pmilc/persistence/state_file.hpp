// Learning-memory state file: the previous trial's buffers (N rows × C channels of
// double) with the facts that make them meaningful, written atomically
// (temp file in the same directory → fsync → rename → fsync directory) and
// validated completely on load. Layout: src/persistence/state_file_format.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "pmilc/core/controller.hpp"

namespace pmilc::persistence {

inline constexpr char kStateMagic[8] = {'P', 'M', 'I', 'L', 'C', 'S', 'T', '\0'};
inline constexpr std::uint32_t kStateFormatVersion = 1;
inline constexpr std::size_t kStateHeaderBytes = 80;
// Version 2 = version 1 plus the θ̂ section of [controller.theta] (issue 14) at offsets 80–127, written only
// when the state carries θ̂; without θ̂ the file stays version 1, byte for byte as before.
inline constexpr std::uint32_t kStateFormatVersionTheta = 2;
inline constexpr std::size_t kStateHeaderBytesTheta = 128;
// Upper bound on N·C accepted from any file (64 Mi doubles = 512 MiB): a length field
// beyond it is rejected before anything is allocated.
inline constexpr std::uint64_t kMaxStateValues = 64ull << 20;
// Upper bound on a trial index in a file (2^53: exact as a double, so Python/JSON readers agree;
// 285 000 years of 1 ms trials). A larger one is refused at load (issue 19 item 5: 2^63 − 1 wrapped
// the next trial negative and silently stopped every save).
inline constexpr std::uint64_t kMaxTrialIndex = 1ull << 53;

// What the running configuration permits a channel's stored values to be (issue 19 item 4):
// |value| ≤ max_abs. Built by the daemon from the config (state_store.cpp, channel_bounds).
struct ChannelBound {
  std::string name;                 // the law's channel name, for the message
  double max_abs = 0.0;             // [the channel's unit]; +inf: finiteness only
  std::string why;                  // where the bound comes from, e.g. "valve range [0, 6e5] Pa"
};

// The trial-domain θ̂ (src/theta) the buffers were learned with: the next trial runs with it.
struct ThetaState {
  double spring_scale = 1.0, damping_scale = 1.0;  // K, B factors of the model [1]
  double lag_s = 0.0;                              // τ̂ [s]
  std::int64_t fitted_trial = 0, applied_trial = 0;
};
// The [controller.theta] box: a θ̂ outside it is refused at load like a corrupt file (out_of_bounds).
struct ThetaBounds {
  double spring_min = 0.0, spring_max = 0.0, damping_min = 0.0, damping_max = 0.0, lag_min_s = 0.0, lag_max_s = 0.0;
};

// Stable on-disk codes of the controller kinds (never reorder; append new kinds).
[[nodiscard]] std::uint32_t kind_code(core::ControllerKind k) noexcept;

// What a file must match to be used (from the running configuration).
struct StateExpectation {
  std::uint64_t trial_length = 0;  // N = T/dt
  std::uint64_t channels = 0;      // C
  double dt_s = 0.0;               // tick period [s]; compared exactly (bit pattern)
  core::ControllerKind kind = core::ControllerKind::rcilc_sampled;
  std::uint64_t settings_hash = 0;  // caller's hash of the settings that give the buffers meaning
  std::vector<ChannelBound> bounds;  // per channel, checked at load; empty: finiteness only
  // Per-section digests of the settings (header offset 44; 0 in files written before them): a
  // difference is a mismatch too, and names the sections that changed (daemon/settings_hash.hpp).
  std::uint32_t section_fingerprint = 0;
  // Load buffers written under other settings (same N, C, dt, kind) anyway: the operator's
  // deliberate change (pmilcd --carry-buffers). Bounds are still checked.
  bool accept_settings_change = false;
  // [controller.theta] enabled: the box a file's θ̂ must lie in. nullopt: a file's θ̂ is read, not checked.
  std::optional<ThetaBounds> theta;
};

struct LearningState {
  StateExpectation meta;
  std::uint64_t trial_index = 0;  // index of the trial whose buffers these are
  // Column-major N×C (channel ch, phase k at data[ch·N + k]) — Eigen's default layout.
  std::vector<double> data;
  std::optional<ThetaState> theta;  // written as version 2 when present; a version-1 file loads without
};

enum class LoadError {
  none,
  missing,          // no such file
  unreadable,       // open/read failed for another reason (permissions, I/O error, not a file)
  zero_length,      // empty file
  truncated,        // shorter than its header or its declared payload
  bad_magic,
  bad_version,
  bad_length,       // length field inconsistent with N·C, trailing bytes, or beyond kMaxStateValues
  checksum,         // a flipped bit anywhere
  non_finite,       // intact checksum but a NaN/±inf value in the payload (never a learned buffer)
  out_of_bounds,    // intact checksum, finite, but outside what the configuration permits (ChannelBound)
  bad_trial_index,  // intact checksum, trial index > kMaxTrialIndex
  // Mismatches: an intact file written for other settings (the daemon refuses or ignores it as configured).
  mismatch_trial_length,
  mismatch_channels,
  mismatch_dt,
  mismatch_kind,
  mismatch_settings_hash,
};

[[nodiscard]] std::string_view to_string(LoadError e) noexcept;
// Intact file, other settings (as opposed to corruption or absence).
[[nodiscard]] constexpr bool is_mismatch(LoadError e) noexcept {
  return e >= LoadError::mismatch_trial_length;
}
[[nodiscard]] constexpr bool is_corruption(LoadError e) noexcept {
  return e >= LoadError::zero_length && e <= LoadError::bad_trial_index;
}

struct LoadResult {
  LoadError error = LoadError::none;
  std::string message;  // one line naming the file and what is wrong; empty when ok
  LearningState state;  // valid only when error == none
  std::uint32_t file_section_fingerprint = 0;  // the file's, once its checksum passed
  bool settings_changed = false;  // loaded with accept_settings_change although the settings differ
  [[nodiscard]] bool ok() const noexcept { return error == LoadError::none; }
};

struct SaveResult {
  bool ok = false;
  int sys_errno = 0;
  std::string message;  // one line when !ok
};

// Never throws; never allocates more than expect.trial_length·expect.channels doubles.
[[nodiscard]] LoadResult load_state(const std::filesystem::path& file, const StateExpectation& expect);

// Writes dir/name atomically. Creates dir (mode 0700) if missing; the file is 0600.
// Refuses when dir or dir/name is a symlink. On failure the previous file is intact.
// Not for the RT thread (syscalls, fsync). Never throws.
[[nodiscard]] SaveResult save_state(const std::filesystem::path& dir, std::string_view name, const LearningState& state);

// Encodes header+payload exactly as written to disk (for tests and fuzz seeds).
[[nodiscard]] std::vector<unsigned char> encode_state(const LearningState& state);

// FNV-1a 64-bit over bytes (the file checksum; every single-byte change alters it).
[[nodiscard]] std::uint64_t fnv1a64(const unsigned char* p, std::size_t n, std::uint64_t h = 0xcbf29ce484222325ull) noexcept;

// Copies a LearningMemory's previous-trial buffers into a state / back (dimension-checked).
[[nodiscard]] LearningState snapshot_previous(const core::LearningMemory& mem, const StateExpectation& meta,
                                              std::uint64_t trial_index);
// Returns false (and leaves mem unchanged) if the dimensions differ.
bool restore_previous(const LearningState& s, core::LearningMemory& mem) noexcept;

}  // namespace pmilc::persistence
