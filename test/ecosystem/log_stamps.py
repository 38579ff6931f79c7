"""The recorded log's time stamps (fixture ecosystem_log; issue 18 findings 3 and 4):

* utime of every PMILC_* message is Unix-epoch µs: within 2 s of lcm-logger's own receive stamp
  (CLOCK_REALTIME [µs]) of that event — the daemon publishes a tick a few ms after it happened, so
  2 s only allows for a loaded machine; a CLOCK_MONOTONIC utime (seconds since boot) is off by ~56
  years;
* the monotonic stamps are kept: PMILC_STATE.wake_mono_us increases tick by tick and spans at least
  the ticks' periods (absolute deadlines: the loop never runs ahead; how far behind depends on the
  machine's load, not checked), and utime − wake_mono_us is the same offset on every message to 1 ms (no NTP step in
  a 1 s run; the offset is read at publish time, so it varies by a few µs of preemption);
* log format version 3 in PMILC_CONFIG;
* sample_age_ns ≥ 0 on every tick (the sim backend), and meaningful: a new sample (sample_sequence
  advanced) is taken one tick (1 ms) after the previous tick's write at that tick's wake-up, or at
  this read if the loop woke earlier, so age = max(0, Δwake − 1 ms), checked to 1 µs (wake_mono_us
  is truncated to µs). Exact on any load.

usage: log_stamps.py LOG
"""
import statistics
import sys

import lcm

from pmilc_tools.lcm_types import import_types

t = import_types("pmilc_lcm", "log_stamps")
log = sys.argv[1]
failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    failures += not ok


decoders = {"PMILC_STATE": t.pmilc_state_t, "PMILC_TRIAL": t.pmilc_trial_t, "PMILC_EVENT": t.pmilc_event_t,
            "PMILC_BUFFERS": t.pmilc_buffers_t, "PMILC_CONFIG": t.pmilc_config_t}
mono_field = {"PMILC_STATE": "wake_mono_us", "PMILC_TRIAL": "end_mono_us", "PMILC_EVENT": "mono_us",
              "PMILC_BUFFERS": "mono_us"}
worst, offsets, states, version = 0, [], [], None
for ev in lcm.EventLog(log, "r"):
    if ev.channel not in decoders:
        continue
    m = decoders[ev.channel].decode(ev.data)
    worst = max(worst, abs(m.utime - ev.timestamp))
    if ev.channel in mono_field:
        offsets.append(m.utime - getattr(m, mono_field[ev.channel]))
    if ev.channel == "PMILC_STATE":
        states.append(m)
    if ev.channel == "PMILC_CONFIG":
        version = m.log_format_version
check(worst < 2_000_000, f"every utime within 2 s of lcm-logger's receive stamp (worst {worst} µs)")
check(max(offsets) - min(offsets) < 1000, f"utime − monotonic stamp is one offset to 1 ms (spread {max(offsets) - min(offsets)} µs)")
d = [b.wake_mono_us - a.wake_mono_us for a, b in zip(states, states[1:])]
span = states[-1].wake_mono_us - states[0].wake_mono_us
check(min(d) > 0 and span >= 0.99 * (len(states) - 1) * 1000,
      f"wake_mono_us increasing, spans {span} µs ≥ 0.99 × {len(states) - 1} periods (median step {statistics.median(d)} µs)")
check(version == t.pmilc_config_t.LOG_FORMAT_VERSION == 3, f"log format version {version}")
ages = sorted(s.sample_age_ns for s in states)
check(ages[0] >= 0, f"sample_age_ns ≥ 0 on every tick (min {ages[0]} ns over {len(ages)} ticks)")
off = [(b.trial, b.k, b.sample_age_ns, b.wake_mono_us - a.wake_mono_us) for a, b in zip(states, states[1:])
       if b.sample_sequence != a.sample_sequence
       and abs(b.sample_age_ns - max(0, (b.wake_mono_us - a.wake_mono_us) * 1000 - 1_000_000)) > 1000]
check(not off, f"a new sample's age = max(0, Δwake − 1 ms) to 1 µs (off, first 3: {off[:3]})")
sys.exit(1 if failures else 0)
