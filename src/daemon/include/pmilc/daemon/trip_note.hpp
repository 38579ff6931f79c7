// The stall behind a supervisor trip, from the run's own lateness record (issue 17): the ticks
// the supervisor kept up to and including the tripping one (EventSlot::states) hold each tick's
// wake-up lateness, the periods it spanned and its sample's age, so the trip event can say
// whether the loop or the link stalled before it, and by how much — or that neither did.
// Non-RT (the telemetry worker builds the event text); never called on the RT thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "pmilc/runtime/tick_record.hpp"

namespace pmilc::daemon {

// "stall: …" naming the largest wake-up lateness in h[0..n) (with its trial and k), the most
// periods one tick spanned, and the tripping tick's (h[n−1]) sample age; or "no stall: …" when
// every tick woke within one period and spanned one period (a cause other than timing).
[[nodiscard]] std::string stall_note(const runtime::TickRecord* h, std::size_t n, std::int64_t period_ns);

}  // namespace pmilc::daemon
