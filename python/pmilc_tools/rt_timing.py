"""Real-time helpers for a Python periodic loop (pmilc-rig's node tick): SCHED_FIFO where the
process is permitted, locked memory, the garbage collector kept out of the hot loop, and the
gap distribution of the loop's output (the host sees a gap, not a tick count).

Why: the daemon trips `sensor-stale` when no new sample arrives for `supervisor.stale_after_s`
(5 ms in configs/rig-hw.toml); a SCHED_OTHER Python loop on a loaded 2-core host was descheduled
for longer than that (issue 17), and a gen-2 collection of a large heap takes milliseconds."""

from __future__ import annotations

import ctypes
import gc
import json
import math
import os
import sys

_MCL_CURRENT, _MCL_FUTURE = 1, 2


def enter_realtime(priority: int, log=sys.stderr, quiet: bool = False) -> bool:
    """SCHED_FIFO `priority` and mlockall for this process; one clear line either way (quiet: the
    refusals only).
    -> True when SCHED_FIFO was set (memory locking failing alone only prints its line)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as e:
        print(f"pmilc-rig: SCHED_FIFO {priority} not permitted ({e.strerror}; needs root, CAP_SYS_NICE or an "
              f"RLIMIT_RTPRIO ≥ {priority}): running SCHED_OTHER, SENSOR gaps under load are likely "
              f"(--no-realtime: do not ask)",
              file=log, flush=True)
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
        print(f"pmilc-rig: mlockall failed ({os.strerror(ctypes.get_errno())}): page faults may add latency",
              file=log, flush=True)
    if not quiet:
        print(f"pmilc-rig: SCHED_FIFO {priority}, memory locked", file=log, flush=True)
    return True


class GcPaused:
    """Collects once, freezes the survivors (gc.freeze: never scanned again) and disables the
    collector for the with-block, so no automatic collection lands inside a tick. The hot loop makes
    no reference cycles (frames are bytes and tuples); should something else (an exception's
    traceback, a library) leave some, `collect_in_slack` collects the young generation only, bounded,
    and only where the loop has time to spare before its next deadline. On exit the collector is
    restored and run once."""

    GEN0_BUDGET = 700  # CPython's own gen-0 threshold: objects allocated and not freed since the last pass

    def __enter__(self):
        self.was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        gc.disable()
        self.slack_collections = 0
        self.slack_found = 0
        return self

    def collect_in_slack(self, slack_s: float, min_slack_s: float) -> bool:
        """Called after a tick's work with the time left to its next deadline: a gen-0 pass (a few
        hundred young objects: tens of µs) when the budget is used up and slack_s ≥ min_slack_s."""
        if gc.get_count()[0] < self.GEN0_BUDGET or slack_s < min_slack_s:
            return False
        self.slack_found += gc.collect(0)
        self.slack_collections += 1
        return True

    def __exit__(self, *exc):
        gc.unfreeze()
        if self.was_enabled:
            gc.enable()
        self.cycles_found = gc.collect()  # what the loop left for the collector (expected 0)
        return False


class GapStats:
    """Histogram of the intervals between successive events (SENSOR frames sent) in 10 µs bins
    up to 1 s (fixed memory for any run length; percentiles exact to 10 µs), plus the exact max."""

    BIN_S = 10e-6
    NBINS = 100_000

    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.bins = [0] * (self.NBINS + 1)  # last bin: ≥ 1 s
        self.n = 0
        self.max_s = 0.0
        self.over = 0  # gaps > limit_s
        self.last: float | None = None

    def event(self, t: float) -> None:
        if self.last is not None:
            g = t - self.last
            self.bins[min(int(g / self.BIN_S), self.NBINS)] += 1
            self.n += 1
            if g > self.max_s:
                self.max_s = g
            if g > self.limit_s:
                self.over += 1
        self.last = t

    def percentile_s(self, p: float) -> float:
        """Upper edge of the bin holding the p-th percentile (p in 0..100)."""
        if self.n == 0:
            return math.nan
        rank, acc = max(1, math.ceil(round(p / 100.0 * self.n, 9))), 0  # round: 0.999·1000 is 999.0000000000001
        for i, c in enumerate(self.bins):
            acc += c
            if acc >= rank:
                return min((i + 1) * self.BIN_S, self.max_s)
        return self.max_s

    def summary(self) -> dict:
        return {"gaps": self.n, "p50_us": self.percentile_s(50) * 1e6, "p99_us": self.percentile_s(99) * 1e6,
                "p99_9_us": self.percentile_s(99.9) * 1e6, "max_us": self.max_s * 1e6,
                "limit_us": self.limit_s * 1e6, "over_limit": self.over}

    def report(self, where: str, log=sys.stderr) -> dict:
        """One line on `log`; the summary as JSON to `where` unless it is "-"."""
        s = self.summary()
        print(f"pmilc-rig: SENSOR gaps: {s['gaps']} intervals, p50 {s['p50_us']:.0f} µs, p99 {s['p99_us']:.0f} µs, "
              f"p99.9 {s['p99_9_us']:.0f} µs, max {s['max_us']:.0f} µs; {s['over_limit']} > {s['limit_us']:.0f} µs",
              file=log, flush=True)
        if where != "-":
            with open(where, "w") as f:
                json.dump(s, f, indent=1)
        return s
