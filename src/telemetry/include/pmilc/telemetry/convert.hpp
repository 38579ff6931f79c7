// TickRecord ↔ LCM message conversions (non-RT side only: LCM types own std::vector/std::string).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "pmilc/runtime/tick_record.hpp"
#include "pmilc_lcm/pmilc_event_t.hpp"
#include "pmilc_lcm/pmilc_state_t.hpp"

namespace pmilc::telemetry {

// Unix-epoch µs of a CLOCK_MONOTONIC instant [µs], through the realtime − monotonic offset read now
// (non-RT side: the conversion happens at publish time, a few ms after the instant at most; an
// NTP step in between shifts utime, never the *_mono_us stamps).
[[nodiscard]] std::int64_t epoch_us_of_mono_us(std::int64_t mono_us) noexcept;
[[nodiscard]] std::int64_t epoch_now_us() noexcept;

[[nodiscard]] pmilc_lcm::pmilc_state_t to_lcm(const runtime::TickRecord& r);
[[nodiscard]] runtime::TickRecord from_lcm(const pmilc_lcm::pmilc_state_t& m);

// An event at CLOCK_MONOTONIC mono_us [µs] (utime: its Unix-epoch µs) with the given history (oldest first; may be empty).
[[nodiscard]] pmilc_lcm::pmilc_event_t make_event(std::int64_t mono_us, std::int64_t trial, std::int32_t k,
                                                  std::int8_t severity, std::int16_t reason, std::string text,
                                                  const runtime::TickRecord* history, std::size_t history_size);

}  // namespace pmilc::telemetry
