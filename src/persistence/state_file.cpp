#include "pmilc/persistence/state_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iterator>

#include "pmilc/persistence/state_dir.hpp"

namespace pmilc::persistence {
namespace {

static_assert(std::endian::native == std::endian::little, "state files are little-endian; add byte swapping for this target");
static_assert(sizeof(double) == 8);

// Header field offsets [bytes] (see state_file_format.md).
constexpr std::size_t kOffVersion = 8, kOffHeaderBytes = 12, kOffN = 16, kOffC = 24, kOffDt = 32, kOffKind = 40,
                      kOffSections = 44, kOffHash = 48, kOffTrial = 56, kOffPayload = 64, kOffChecksum = 72;
// Version 2's θ̂ section (after the version-1 header; covered by the checksum after byte 72's field).
constexpr std::size_t kOffThetaK = 80, kOffThetaB = 88, kOffThetaLag = 96, kOffThetaFitted = 104, kOffThetaApplied = 112,
                      kOffThetaReserved = 120;

template <typename T>
void put(unsigned char* b, std::size_t off, T v) noexcept { std::memcpy(b + off, &v, sizeof v); }
template <typename T>
T get(const unsigned char* b, std::size_t off) noexcept {
  T v;
  std::memcpy(&v, b + off, sizeof v);
  return v;
}

std::string err_text(int e) { return std::string(std::strerror(e)); }

struct Fd {
  int fd = -1;
  ~Fd() { if (fd >= 0) ::close(fd); }
};

bool read_exact(int fd, unsigned char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}

bool write_all(int fd, const unsigned char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (w == 0) errno = EIO;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

LoadResult fail(LoadError e, const std::filesystem::path& f, const std::string& what) {
  LoadResult r;
  r.error = e;
  r.message = "state file " + f.string() + ": " + what;
  return r;
}

}  // namespace

std::uint32_t kind_code(core::ControllerKind k) noexcept {
  switch (k) {
    case core::ControllerKind::rcilc_sampled: return 1;
    case core::ControllerKind::rcilc_paper: return 2;
    case core::ControllerKind::pd_ilc: return 3;
    case core::ControllerKind::inverse_ilc: return 4;
    case core::ControllerKind::noilc: return 5;
  }
  return 0;
}

std::string_view to_string(LoadError e) noexcept {
  switch (e) {
    case LoadError::none: return "ok";
    case LoadError::missing: return "missing";
    case LoadError::unreadable: return "unreadable";
    case LoadError::zero_length: return "zero-length";
    case LoadError::truncated: return "truncated";
    case LoadError::bad_magic: return "bad-magic";
    case LoadError::bad_version: return "bad-version";
    case LoadError::bad_length: return "bad-length";
    case LoadError::checksum: return "checksum";
    case LoadError::non_finite: return "non-finite";
    case LoadError::out_of_bounds: return "out-of-bounds";
    case LoadError::bad_trial_index: return "bad-trial-index";
    case LoadError::mismatch_trial_length: return "mismatch-trial-length";
    case LoadError::mismatch_channels: return "mismatch-channels";
    case LoadError::mismatch_dt: return "mismatch-dt";
    case LoadError::mismatch_kind: return "mismatch-kind";
    case LoadError::mismatch_settings_hash: return "mismatch-settings-hash";
  }
  return "unknown";
}

std::uint64_t fnv1a64(const unsigned char* p, std::size_t n, std::uint64_t h) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

std::vector<unsigned char> encode_state(const LearningState& s) {
  const std::size_t payload = s.data.size() * sizeof(double);
  const std::size_t hb = s.theta ? kStateHeaderBytesTheta : kStateHeaderBytes;
  std::vector<unsigned char> b(hb + payload, 0);
  std::memcpy(b.data(), kStateMagic, sizeof kStateMagic);
  put<std::uint32_t>(b.data(), kOffVersion, s.theta ? kStateFormatVersionTheta : kStateFormatVersion);
  put<std::uint32_t>(b.data(), kOffHeaderBytes, static_cast<std::uint32_t>(hb));
  put<std::uint64_t>(b.data(), kOffN, s.meta.trial_length);
  put<std::uint64_t>(b.data(), kOffC, s.meta.channels);
  put<double>(b.data(), kOffDt, s.meta.dt_s);
  put<std::uint32_t>(b.data(), kOffKind, kind_code(s.meta.kind));
  put<std::uint32_t>(b.data(), kOffSections, s.meta.section_fingerprint);
  put<std::uint64_t>(b.data(), kOffHash, s.meta.settings_hash);
  put<std::uint64_t>(b.data(), kOffTrial, s.trial_index);
  put<std::uint64_t>(b.data(), kOffPayload, payload);
  if (s.theta) {
    put<double>(b.data(), kOffThetaK, s.theta->spring_scale);
    put<double>(b.data(), kOffThetaB, s.theta->damping_scale);
    put<double>(b.data(), kOffThetaLag, s.theta->lag_s);
    put<std::int64_t>(b.data(), kOffThetaFitted, s.theta->fitted_trial);
    put<std::int64_t>(b.data(), kOffThetaApplied, s.theta->applied_trial);
    put<std::uint64_t>(b.data(), kOffThetaReserved, 0);
  }
  if (payload) std::memcpy(b.data() + hb, s.data.data(), payload);
  std::uint64_t h = fnv1a64(b.data(), kOffChecksum);
  h = fnv1a64(b.data() + kStateHeaderBytes, hb - kStateHeaderBytes, h);  // the θ̂ section (none in version 1)
  h = fnv1a64(b.data() + hb, payload, h);
  put<std::uint64_t>(b.data(), kOffChecksum, h);
  return b;
}

LoadResult load_state(const std::filesystem::path& file, const StateExpectation& expect) {
  Fd f;
  // O_NONBLOCK: a FIFO planted under the name must not block start-up in open() (issue 19 item 11).
  f.fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (f.fd < 0) {
    const int e = errno;
    return fail(e == ENOENT ? LoadError::missing : LoadError::unreadable, file,
                e == ENOENT ? "missing (no such file)" : "cannot open: " + err_text(e));
  }
  struct stat st{};
  if (::fstat(f.fd, &st) != 0) return fail(LoadError::unreadable, file, "cannot stat: " + err_text(errno));
  if (!S_ISREG(st.st_mode)) return fail(LoadError::unreadable, file, "not a regular file");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (size == 0) return fail(LoadError::zero_length, file, "zero length (empty file)");
  if (size < kStateHeaderBytes)
    return fail(LoadError::truncated, file, "truncated: " + std::to_string(size) + " B, shorter than the " +
                                                std::to_string(kStateHeaderBytes) + " B header");
  unsigned char h[kStateHeaderBytesTheta] = {};
  if (!read_exact(f.fd, h, kStateHeaderBytes)) return fail(LoadError::unreadable, file, "read error in header: " + err_text(errno));
  if (std::memcmp(h, kStateMagic, sizeof kStateMagic) != 0)
    return fail(LoadError::bad_magic, file, "wrong magic (not a pmilc state file)");
  const auto version = get<std::uint32_t>(h, kOffVersion);
  if (version != kStateFormatVersion && version != kStateFormatVersionTheta)
    return fail(LoadError::bad_version, file, "format version " + std::to_string(version) + ", this build reads " +
                                                  std::to_string(kStateFormatVersion) + " and " +
                                                  std::to_string(kStateFormatVersionTheta) + " (with θ̂)");
  const bool has_theta = version == kStateFormatVersionTheta;
  const std::size_t hb = has_theta ? kStateHeaderBytesTheta : kStateHeaderBytes;
  const auto header_bytes = get<std::uint32_t>(h, kOffHeaderBytes);
  const auto n = get<std::uint64_t>(h, kOffN);
  const auto c = get<std::uint64_t>(h, kOffC);
  const auto payload = get<std::uint64_t>(h, kOffPayload);
  if (header_bytes != hb)
    return fail(LoadError::bad_length, file, "header length field " + std::to_string(header_bytes) + " B, expected " +
                                                 std::to_string(hb) + " for format version " + std::to_string(version));
  if (size < hb)
    return fail(LoadError::truncated, file, "truncated: " + std::to_string(size) + " B, shorter than the " +
                                                std::to_string(hb) + " B header");
  if (has_theta && !read_exact(f.fd, h + kStateHeaderBytes, hb - kStateHeaderBytes))
    return fail(LoadError::unreadable, file, "read error in the θ̂ section: " + err_text(errno));
  // Length field: checked against N·C (overflow-safe, bounded) and the real file size.
  if (n != 0 && c > kMaxStateValues / n)
    return fail(LoadError::bad_length, file, "N·C = " + std::to_string(n) + "·" + std::to_string(c) + " exceeds the limit of " +
                                                 std::to_string(kMaxStateValues) + " values");
  if (payload != n * c * sizeof(double))
    return fail(LoadError::bad_length, file, "payload length field " + std::to_string(payload) + " B does not match N·C·8 = " +
                                                 std::to_string(n * c * sizeof(double)) + " B");
  if (size < hb + payload)
    return fail(LoadError::truncated, file, "truncated: " + std::to_string(size) + " B, header declares " +
                                                std::to_string(hb + payload) + " B");
  if (size > hb + payload)
    return fail(LoadError::bad_length, file, std::to_string(size - hb - payload) + " trailing bytes after the payload");
  // Checksum streamed in fixed chunks: corruption is found before any mismatch verdict
  // and before allocating anything sized by the file.
  std::uint64_t sum = fnv1a64(h, kOffChecksum);
  sum = fnv1a64(h + kStateHeaderBytes, hb - kStateHeaderBytes, sum);
  unsigned char chunk[4096];
  for (std::uint64_t left = payload; left > 0;) {
    const std::size_t take = left < sizeof chunk ? static_cast<std::size_t>(left) : sizeof chunk;
    if (!read_exact(f.fd, chunk, take)) return fail(LoadError::truncated, file, "payload read failed (file shrank?)");
    sum = fnv1a64(chunk, take, sum);
    left -= take;
  }
  if (sum != get<std::uint64_t>(h, kOffChecksum))
    return fail(LoadError::checksum, file, "checksum mismatch (corrupted: a bit differs from what was written)");

  const auto dt = get<double>(h, kOffDt);
  const auto kind = get<std::uint32_t>(h, kOffKind);
  const auto hash = get<std::uint64_t>(h, kOffHash);
  if (n != expect.trial_length)
    return fail(LoadError::mismatch_trial_length, file, "written for N = " + std::to_string(n) + " ticks per trial, configured N = " +
                                                            std::to_string(expect.trial_length));
  if (c != expect.channels)
    return fail(LoadError::mismatch_channels, file, "written with " + std::to_string(c) + " channels, the controller has " +
                                                        std::to_string(expect.channels));
  if (std::bit_cast<std::uint64_t>(dt) != std::bit_cast<std::uint64_t>(expect.dt_s))
    return fail(LoadError::mismatch_dt, file, "written for dt = " + std::to_string(dt) + " s, configured dt = " +
                                                  std::to_string(expect.dt_s) + " s");
  if (kind != kind_code(expect.kind))
    return fail(LoadError::mismatch_kind, file, "written by controller kind code " + std::to_string(kind) + ", configured " +
                                                    std::string(core::to_string(expect.kind)) + " (code " +
                                                    std::to_string(kind_code(expect.kind)) + ")");
  const auto sections = get<std::uint32_t>(h, kOffSections);
  const bool changed = hash != expect.settings_hash || sections != expect.section_fingerprint;
  if (changed && !expect.accept_settings_change) {
    LoadResult r = fail(LoadError::mismatch_settings_hash, file, "settings hash differs (learned under other settings)");
    r.file_section_fingerprint = sections;
    return r;
  }

  if (const auto trial = get<std::uint64_t>(h, kOffTrial); trial > kMaxTrialIndex)
    return fail(LoadError::bad_trial_index, file, "trial index " + std::to_string(trial) + " exceeds the limit " +
                                                      std::to_string(kMaxTrialIndex) + " (valid checksum; rejected)");

  // Everything checked: now read the payload for real (size = expected N·C).
  LoadResult r;
  r.state.meta = expect;
  r.state.trial_index = get<std::uint64_t>(h, kOffTrial);
  r.file_section_fingerprint = sections;
  r.settings_changed = changed;
  r.state.data.resize(static_cast<std::size_t>(n * c));
  if (::lseek(f.fd, static_cast<off_t>(hb), SEEK_SET) < 0 ||
      !read_exact(f.fd, reinterpret_cast<unsigned char*>(r.state.data.data()), static_cast<std::size_t>(payload)))
    return fail(LoadError::unreadable, file, "payload re-read failed: " + err_text(errno));
  // The file could change between the two reads; re-verify what we keep.
  std::uint64_t sum2 = fnv1a64(h, kOffChecksum);
  sum2 = fnv1a64(h + kStateHeaderBytes, hb - kStateHeaderBytes, sum2);
  sum2 = fnv1a64(reinterpret_cast<const unsigned char*>(r.state.data.data()), static_cast<std::size_t>(payload), sum2);
  if (sum2 != sum) return fail(LoadError::checksum, file, "changed while being read");
  // Finiteness first: the learning laws never store NaN/inf, a file holding one was not theirs.
  for (std::size_t i = 0; i < r.state.data.size(); ++i)
    if (!std::isfinite(r.state.data[i]))
      return fail(LoadError::non_finite, file, "non-finite value (NaN or inf) at channel " + std::to_string(i / n) +
                                                   ", phase " + std::to_string(i % n) + " (valid checksum; rejected)");
  if (has_theta) {
    ThetaState t;
    t.spring_scale = get<double>(h, kOffThetaK);
    t.damping_scale = get<double>(h, kOffThetaB);
    t.lag_s = get<double>(h, kOffThetaLag);
    t.fitted_trial = get<std::int64_t>(h, kOffThetaFitted);
    t.applied_trial = get<std::int64_t>(h, kOffThetaApplied);
    if (!std::isfinite(t.spring_scale) || !std::isfinite(t.damping_scale) || !std::isfinite(t.lag_s))
      return fail(LoadError::non_finite, file, "non-finite θ̂ (valid checksum; rejected)");
    if (const auto& b = expect.theta;
        b && !(t.spring_scale >= b->spring_min && t.spring_scale <= b->spring_max && t.damping_scale >= b->damping_min &&
               t.damping_scale <= b->damping_max && t.lag_s >= b->lag_min_s && t.lag_s <= b->lag_max_s)) {
      char v[240];
      std::snprintf(v, sizeof v,
                    "θ̂ (K %.6g, B %.6g, lag %.6g s) outside the [controller.theta] box (K [%.6g, %.6g], B [%.6g, %.6g], "
                    "lag [%.6g, %.6g] s; valid checksum; rejected)",
                    t.spring_scale, t.damping_scale, t.lag_s, b->spring_min, b->spring_max, b->damping_min,
                    b->damping_max, b->lag_min_s, b->lag_max_s);
      return fail(LoadError::out_of_bounds, file, v);
    }
    r.state.theta = t;
  }
  // Finite but beyond what the configuration lets the law store (a hand-made or foreign file):
  // applied, it would drive the valve before the supervisor sees any violation.
  for (std::size_t i = 0; i < r.state.data.size() && !expect.bounds.empty(); ++i) {
    const std::size_t ch = i / n;
    if (ch >= expect.bounds.size()) break;
    const ChannelBound& b = expect.bounds[ch];
    if (std::abs(r.state.data[i]) > b.max_abs) {
      char v[64];
      std::snprintf(v, sizeof v, "%.6g outside ±%.6g", r.state.data[i], b.max_abs);
      const std::string msg = "channel " + std::to_string(ch) + " (" + b.name + "), phase " + std::to_string(i % n) +
                              ": " + v + " (" + b.why + "; valid checksum; rejected)";
      r.state.data.clear();
      r.state.data.shrink_to_fit();
      return fail(LoadError::out_of_bounds, file, msg);
    }
  }
  return r;
}

SaveResult save_state(const std::filesystem::path& dir_as_given, std::string_view name, const LearningState& s) {
  // "linkdir/" would make the kernel resolve the last component despite O_NOFOLLOW: drop trailing '/'.
  std::filesystem::path dir = dir_as_given;
  while (!dir.has_filename() && dir.has_relative_path()) dir = dir.parent_path();
  SaveResult r;
  auto bad = [&](int e, const std::string& what) {
    r.ok = false;
    r.sys_errno = e;
    r.message = "state file " + (dir / std::string(name)).string() + ": " + what + (e ? ": " + err_text(e) : std::string());
    return r;
  };
  if (name.empty() || name.find('/') != std::string_view::npos || name == "." || name == "..")
    return bad(0, "invalid file name");
  if (s.data.size() != s.meta.trial_length * s.meta.channels) return bad(0, "data size is not N·C");
  if (const std::string why = foreign_symlink_on_path(dir); !why.empty()) return bad(0, why);
  if (::mkdir(dir.c_str(), 0700) != 0 && errno != EEXIST) return bad(errno, "cannot create directory");
  Fd d;
  d.fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (d.fd < 0) {
    const int e = errno;
    return bad(e, e == ELOOP || e == ENOTDIR ? "directory is a symlink or not a directory, refusing to write" : "cannot open directory");
  }
  const std::string fname(name);
  struct stat st{};
  // An existing directory another user can write lets that user replace the learned buffers by a
  // rename (or, sticky, plant the temp name first): refuse it rather than write there (ours are 0700).
  if (::fstat(d.fd, &st) == 0 && (st.st_mode & (S_IWGRP | S_IWOTH)) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    return bad(0, std::string("directory is writable by group or others (mode ") + mode +
                      "): another user could replace the file; refusing to write (chmod go-w it)");
  }
  if (::fstatat(d.fd, fname.c_str(), &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISLNK(st.st_mode))
    return bad(0, "is a symlink, refusing to write through it");
  const std::string tmp = "." + fname + ".tmp";
  (void)::unlinkat(d.fd, tmp.c_str(), 0);  // a stale temp from a killed writer (unlink never follows links)
  Fd t;
  t.fd = ::openat(d.fd, tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (t.fd < 0) return bad(errno, "cannot create temp file " + tmp);
  const std::vector<unsigned char> bytes = encode_state(s);
  if (!write_all(t.fd, bytes.data(), bytes.size()) || ::fsync(t.fd) != 0) {
    const int e = errno;
    (void)::unlinkat(d.fd, tmp.c_str(), 0);
    return bad(e, "writing temp file failed (previous file kept)");
  }
  if (::close(t.fd) != 0) {
    t.fd = -1;
    const int e = errno;
    (void)::unlinkat(d.fd, tmp.c_str(), 0);
    return bad(e, "closing temp file failed (previous file kept)");
  }
  t.fd = -1;
  if (::renameat(d.fd, tmp.c_str(), d.fd, fname.c_str()) != 0) {
    const int e = errno;
    (void)::unlinkat(d.fd, tmp.c_str(), 0);
    return bad(e, "rename failed (previous file kept)");
  }
  // The rename is durable only once the directory entry is on disk.
  if (::fsync(d.fd) != 0) return bad(errno, "fsync of the directory failed (file renamed, durability unknown)");
  r.ok = true;
  return r;
}

LearningState snapshot_previous(const core::LearningMemory& mem, const StateExpectation& meta, std::uint64_t trial_index) {
  LearningState s;
  s.meta = meta;
  s.meta.trial_length = mem.trial_length();
  s.meta.channels = mem.channels();
  s.trial_index = trial_index;
  const auto& m = mem.previous_trial();
  s.data.assign(m.data(), m.data() + m.size());
  return s;
}

bool restore_previous(const LearningState& s, core::LearningMemory& mem) noexcept {
  if (s.meta.trial_length != mem.trial_length() || s.meta.channels != mem.channels() ||
      s.data.size() != mem.trial_length() * mem.channels())
    return false;
  auto& m = mem.previous_trial_mutable();
  std::memcpy(m.data(), s.data.data(), s.data.size() * sizeof(double));
  return true;
}

}  // namespace pmilc::persistence
