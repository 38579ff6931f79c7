"""Makes a long synthetic pmilcd log from a real recording, for pmilc-report's scale test.

usage: make_synthetic_log.py REAL_LOG OUT_LOG HOURS
Copies CONFIG and the first BUFFERS, then repeats the real log's per-tick STATE
messages (and TRIAL summaries) trial after trial, patching only the trial index in the
encoded bytes (pmilc_state_t/pmilc_trial_t: 8-byte fingerprint, utime, the monotonic stamp, then
trial as a big-endian int64 at byte 24), so writing 3.6 M events takes seconds, not minutes.
"""
import struct
import sys

import lcm

TRIAL_AT = 24  # byte offset of the trial index in pmilc_state_t and pmilc_trial_t (log format 3)

src, dst, hours = sys.argv[1], sys.argv[2], float(sys.argv[3])
states, trials, head = {}, {}, []
for ev in lcm.EventLog(src, "r"):
    if ev.channel == "PMILC_STATE":
        t = struct.unpack_from(">q", ev.data, TRIAL_AT)[0]
        states.setdefault(t, []).append(ev.data)
    elif ev.channel == "PMILC_TRIAL":
        trials[struct.unpack_from(">q", ev.data, TRIAL_AT)[0]] = ev.data
    elif ev.channel in ("PMILC_CONFIG", "PMILC_BUFFERS") and len(head) < 2:
        head.append((ev.channel, ev.data))
src_trials = sorted(states)
n_per = len(states[src_trials[0]])
n_trials = int(hours * 3600 * 1000 / n_per)
w = lcm.EventLog(dst, "w", overwrite=True)
ts = 1_000_000
for ch, d in head:
    w.write_event(ts, ch, d)
for i in range(1, n_trials + 1):
    t_src = src_trials[(i - 1) % len(src_trials)]
    for d in states[t_src]:
        b = bytearray(d)
        struct.pack_into(">q", b, TRIAL_AT, i)
        ts += 1000
        w.write_event(ts, "PMILC_STATE", bytes(b))
    if t_src in trials:
        b = bytearray(trials[t_src])
        struct.pack_into(">q", b, TRIAL_AT, i)
        w.write_event(ts, "PMILC_TRIAL", bytes(b))
w.close()
print(f"{dst}: {n_trials} trials x {n_per} ticks = {n_trials * n_per} states")
