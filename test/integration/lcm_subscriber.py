"""Subscriber side of the netns test: checks what lcm-spy would show while pmilcd runs.

usage: lcm_subscriber.py URL TRIALS N READY_FILE [slow]
Fast mode: every per-tick PMILC_STATE at 1 kHz (k consecutive, Δutime = 1 ms), one
PMILC_TRIAL per trial (trials 1..TRIALS, each T = N ms after the previous), PMILC_BUFFERS
at each trial start. Slow mode: sleeps 5 ms per message (cannot keep up with 1 kHz) and
exits when the last trial summary arrives; it exists to load the publisher.
"""
import select
import statistics
import sys
import time

import lcm
from pmilc_lcm import pmilc_buffers_t, pmilc_state_t, pmilc_trial_t

url, trials, n, ready = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
slow = len(sys.argv) > 5 and sys.argv[5] == "slow"
lc = lcm.LCM(url)
states, summaries, buffers = [], [], []


def on_state(ch, data):
    if slow:
        time.sleep(0.005)
        return
    m = pmilc_state_t.decode(data)
    states.append((m.trial, m.k, m.wake_mono_us))


subs = [lc.subscribe("PMILC_STATE", on_state),
        lc.subscribe("PMILC_TRIAL", lambda ch, data: summaries.append(pmilc_trial_t.decode(data))),
        lc.subscribe("PMILC_BUFFERS", lambda ch, data: buffers.append(pmilc_buffers_t.decode(data)))]
if not slow:  # liblcm's default queue of 30 messages per subscription loses states to a starved subscriber (issue 17)
    for sub in subs:
        sub.set_queue_capacity(100_000)
open(ready, "w").close()
deadline = time.monotonic() + 60.0
while len(summaries) < trials and time.monotonic() < deadline:
    r, _, _ = select.select([lc.fileno()], [], [], 0.1)
    if r:
        lc.handle()
if slow:
    sys.exit(0)
# Let the last trial's tail of states and the final buffers arrive.
end = time.monotonic() + 0.5
while time.monotonic() < end:
    r, _, _ = select.select([lc.fileno()], [], [], 0.05)
    if r:
        lc.handle()

ok = True


def check(cond, msg):
    global ok
    print(("ok   " if cond else "FAIL ") + msg)
    ok = ok and cond


check([s.trial for s in summaries] == list(range(1, trials + 1)), f"trial summaries {[s.trial for s in summaries]}")
check(all(s.n == n for s in summaries), "each summary has N ticks")
# Loopback UDP in a private namespace loses nothing normally; 1 % slack for the kernel's
# socket buffer while the Python callback is slow to start.
want = trials * n
check(len(states) >= 0.99 * want, f"received {len(states)} of {want} per-tick states")
in_order = all((b[0], b[1]) > (a[0], a[1]) for a, b in zip(states, states[1:]))
check(in_order, "states in (trial, k) order")
dts = [b[2] - a[2] for a, b in zip(states, states[1:]) if b[0] == a[0] and b[1] == a[1] + 1]
med = statistics.median(dts) if dts else 0
# wake_mono_us is the tick's wake-up [µs, CLOCK_MONOTONIC; utime is its Unix-epoch µs]: its median spacing is the period (1000 µs) up to the
# wake-up jitter, which is well below 50 µs at the median on a loaded 2-core machine.
check(abs(med - 1000) <= 50, f"median tick spacing {med} µs (configured 1000 µs)")
# The slow subscriber cannot keep up with 1 kHz; the daemon must not notice. Bounds are
# for a loaded, non-RT 2-core CI box (load ~5 seen): the median tick on time (p50 lateness
# < 1 period), trial ends T apart (absolute deadlines) within +20 % for skipped deadlines,
# and no per-tick message dropped inside the daemon (its publisher never blocked).
ends = [s.end_mono_us for s in summaries]
spans = [b - a for a, b in zip(ends, ends[1:])]
# Lower bound 0.98·T, not T: each trial's end_mono_us is a wake-up time, so two of them differ by T
# plus the difference of their wake-up latenesses, which can be negative by some µs.
check(all(0.98 * n * 1000 <= sp <= 1.2 * n * 1000 for sp in spans), f"trial spacing {spans} µs (T = {n * 1000} µs)")
check(all(s.lateness_p50_ns < 1_000_000 for s in summaries),
      f"p50 wake-up lateness per trial {[s.lateness_p50_ns for s in summaries]} ns < 1 period")
check(all(s.telemetry_drops == 0 for s in summaries), f"daemon telemetry drops {[s.telemetry_drops for s in summaries]}")
bt = [b.trial for b in buffers]
check(all(t in bt for t in range(1, trials + 1)), f"PMILC_BUFFERS for trials {bt}")
check(all(b.n == n and b.c == len(b.channel_names) and len(b.data) == b.c for b in buffers), "buffers shape")
sys.exit(0 if ok else 1)
