#!/usr/bin/env python3
"""Prints the deterministic content of a pmilcd LCM log, one line per STATE / TRIAL / BUFFERS message,
for a byte-for-byte comparison of two runs (scripts/check-identical.sh). Wall-clock fields (utime and the
monotonic stamps wake_mono_us / end_mono_us / mono_us, lateness, compute time, sample age, overruns, telemetry drops) are left out: they measure the host.
Doubles are printed with repr (round-trip exact).

usage: dump-lcmlog.py LOG [PREFIX]      (PYTHONPATH must hold the generated pmilc_lcm package)
"""
import sys

import lcm
from pmilc_lcm import pmilc_buffers_t, pmilc_state_t, pmilc_trial_t

TIMING = {"utime", "wake_mono_us", "end_mono_us", "mono_us", "lateness_ns", "compute_ns", "sample_age_ns", "overruns", "telemetry_drops",
          "lateness_p50_ns", "lateness_p99_ns", "lateness_max_ns"}


def fields(m):
    return [(f, getattr(m, f)) for f in m.__slots__ if f not in TIMING]


def main():
    log, prefix = sys.argv[1], (sys.argv[2] if len(sys.argv) > 2 else "PMILC_")
    types = {prefix + "STATE": pmilc_state_t, prefix + "TRIAL": pmilc_trial_t, prefix + "BUFFERS": pmilc_buffers_t}
    # Grouped by channel, in log order within each: the daemon's threads publish STATE (telemetry
    # thread) and BUFFERS/TRIAL (workers) independently, so their interleaving is timing.
    lines = {c: [] for c in types}
    for ev in lcm.EventLog(log, "r"):
        t = types.get(ev.channel)
        if t is None:
            continue
        m = t.decode(ev.data)
        lines[ev.channel].append(ev.channel[len(prefix):] + " " + " ".join(f"{f}={v!r}" for f, v in fields(m)) + "\n")
    for c in types:
        sys.stdout.writelines(lines[c])


if __name__ == "__main__":
    main()
