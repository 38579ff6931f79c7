// TickRecord ↔ LCM message conversions (non-RT side only: LCM types own std::vector/std::string).
#pragma once

#include <cstddef>
#include <string>

#include "pmilc/runtime/tick_record.hpp"
#include "pmilc_lcm/pmilc_event_t.hpp"
#include "pmilc_lcm/pmilc_state_t.hpp"

namespace pmilc::telemetry {

[[nodiscard]] pmilc_lcm::pmilc_state_t to_lcm(const runtime::TickRecord& r);
[[nodiscard]] runtime::TickRecord from_lcm(const pmilc_lcm::pmilc_state_t& m);

// An event with the given history (oldest first; may be empty).
[[nodiscard]] pmilc_lcm::pmilc_event_t make_event(std::int64_t utime_us, std::int64_t trial, std::int32_t k,
                                                  std::int8_t severity, std::int16_t reason, std::string text,
                                                  const runtime::TickRecord* history, std::size_t history_size);

}  // namespace pmilc::telemetry
