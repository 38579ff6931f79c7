// What learned buffers depend on (issue 19 item 8): every scenario section that shapes the
// trial the law learns from — reference, plant (model and load), valve, sensor, the active
// law's gains, constraints, estimator — and the backend that ran them. A state file records
// the whole hash (u64, header offset 48) and one 4-bit digest per section (u32, offset 44), so a
// refusal can name what changed. Not in it: the supervisor, telemetry, persistence, realtime
// and daemon sections, the sensor noise seed, the sim's fault injections, the inactive laws'
// gains: none of them changes what a learned trial means.
#pragma once

#include <cstdint>
#include <string>

#include "pmilc/config/scenario.hpp"

namespace pmilc::daemon {

// FNV-1a over N, dt, kind and every section above except the backend (PMILC_CONFIG records it;
// pmilc-replay recomputes it from the logged text, which does not hold a --backend override).
[[nodiscard]] std::uint64_t settings_hash(const config::Scenario& s);

// Seven 4-bit section digests (bits 0..27: reference, plant, valve, sensor, controller,
// constraints, estimator) and, in bits 28..31, 0x8 | backend (1 sim, 2 hw). Never 0: a file
// written before the digests existed has 0 there.
[[nodiscard]] std::uint32_t section_fingerprint(const config::Scenario& s, bool hw_backend);

// The sections whose digests differ ("valve, estimator"), "backend" included; "" if none do
// (then a changed hash means a change its 4 bits did not catch, 1 in 16 per section).
[[nodiscard]] std::string changed_sections(std::uint32_t file, std::uint32_t now);

}  // namespace pmilc::daemon
