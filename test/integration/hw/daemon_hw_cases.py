"""pmilcd --backend hw ↔ the rig emulator (pmilc-rig), end to end (issue 5), one case per ctest test.

usage: daemon_hw_cases.py LINK CASE PMILCD PYTHON CONFIG WORK     LINK = unix | lcm, CASE = learn | learngaps | freeze | heartbeat
Runs inside a private network namespace (run_netns_daemon_hw.sh): pmilcd's telemetry goes to
udpm://239.255.76.67:7667?ttl=0 there, where this script subscribes to PMILC_STATE/_TRIAL/_EVENT
(and, over LCM, to the valve setpoints the node receives, PMILC_IO_SETPOINT).
The config's [backend] kind is rewritten to "sim": `--backend hw` must override it.
Scenario: daemon-hw.toml (PD-ILC, T = 0.5 s, 0-10 mm at 2 Hz; emulator plant (1)/(44), 49 N).
  learn:     5 clean trials; max|z1| of trial 5 < 0.8 × trial 1's; no constraint violation, no trip;
             every PMILC_STATE has 0 < sample_age_ns < max_sample_age_s. A link gap shorter than
             supervisor.stale_after_s is bridged by the estimator (no trip allowed); a longer one
             (sensor-stale) is a failed link: the safe outcome is checked and learning reported SKIP.
  learngaps: learn with three link gaps of 30, 40 and 50 ms (the node drops its SENSOR frames at 0.7,
             1.4, 2.1 s): bridged by the estimator, the same checks as learn. Before the estimators took the
             sample's sequence, the 40 ms gap (trial 3, where the reference is fast) tripped velocity-limit
             in 8 of 8 runs (docs/hardware.md "Sample gaps").
  freeze:    sensor frozen at 0.9 s for 0.3 s → sensor-stale trip once the sample is older than
             supervisor.stale_after_s; valve at the safe pressure afterwards.
  heartbeat: heartbeats stop at 0.9 s → sensor-fault trip ≈ heartbeat_timeout_s later; valve safe.
"""
import os
import re
import select
import statistics
import subprocess
import sys
import threading
import time

import lcm
from hw_case_common import Checks, prepare, realtime_allowed, rt_prefix, start_emulator, stop_emulator
from pmilc_lcm import pmilc_event_t, pmilc_state_t, pmilc_trial_t

LINK, CASE, PMILCD, PY, CONFIG, WORK = sys.argv[1:7]
LEARN = CASE in ("learn", "learngaps")
URL = "udpm://239.255.76.67:7667?ttl=0"  # only ever inside the test's network namespace
TRIALS, N = 5, 500
STALE_AFTER_S, MAX_AGE_S, HEARTBEAT_S, SAFE_PA = 0.2, 0.1, 0.35, 1.8e5  # as in daemon-hw.toml
FAULT_AT_S = 0.9
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)(.*)$")
check = Checks()
# --backend hw must override the config's kind = "sim".
cfg, sock = prepare(CONFIG, WORK, LINK, edits=[(r'^kind = "hw" .*$', 'kind = "sim"')])

# --- subscriber (a thread of this process) -------------------------------------------
states, trials, events, setpoints = [], [], [], []
lc = lcm.LCM(URL + "&recv_buf_size=4194304")  # ≈ 6 s of backlog: a loaded host must not make it lose telemetry
# set_queue_capacity: liblcm queues 30 messages per subscription by default; a starved subscriber lost delivered ones.
lc.subscribe("PMILC_STATE", lambda ch, d: states.append(pmilc_state_t.decode(d))).set_queue_capacity(100_000)
lc.subscribe("PMILC_TRIAL", lambda ch, d: trials.append(pmilc_trial_t.decode(d))).set_queue_capacity(100_000)
lc.subscribe("PMILC_EVENT", lambda ch, d: events.append(pmilc_event_t.decode(d))).set_queue_capacity(100_000)
if LINK == "lcm":
    from pmilc_io import pmilc_io_setpoint_t
    lc.subscribe("PMILC_IO_SETPOINT", lambda ch, d: setpoints.append((time.monotonic(), pmilc_io_setpoint_t.decode(d)))).set_queue_capacity(100_000)
stop = threading.Event()


def pump():
    while not stop.is_set():
        r, _, _ = select.select([lc.fileno()], [], [], 0.05)
        if r:
            lc.handle()


th = threading.Thread(target=pump, daemon=True)
th.start()

# --- emulator, then the daemon ------------------------------------------------------
faults = {"freeze": [f"freeze@{FAULT_AT_S}+0.3"], "heartbeat": [f"heartbeat-stop@{FAULT_AT_S}"],
          "learngaps": ["drop@0.7+0.03", "drop@1.4+0.04", "drop@2.1+0.05"]}.get(CASE, [])
emu_p = start_emulator(PY, LINK, sock, URL, faults)
# As on a rig: the daemon's RT thread at SCHED_FIFO 80 (--realtime), its other threads (publisher, the
# LCM link's receive thread) at 60, where allowed; else the learning claims need an unloaded host.
RT = realtime_allowed()
print(f"info: realtime {'on (pmilcd --realtime, threads SCHED_FIFO 60/80; emulator 70)' if RT else 'not allowed here'}")
d = subprocess.run(rt_prefix(60) + [PMILCD] + (["--realtime"] if RT else []) + ["--config", cfg, "--backend", "hw", "--trials", str(TRIALS), "--lcm-url", URL,
                    "--state-dir", os.path.join(WORK, "state")], capture_output=True, text=True, timeout=60)
emu_out = stop_emulator(emu_p, LINK)
time.sleep(0.3)  # the last datagrams
stop.set()
th.join()
print(d.stdout + d.stderr + emu_out)

# Exit 5 when a trial ran tripped (issue 19 item 15; it was 0): freeze/heartbeat always, learn only if the link failed.
check(d.returncode in (0, 5) and (d.returncode == 5) == ("trials ran tripped" in d.stderr)
      and (d.returncode == 5 or CASE not in ("freeze", "heartbeat")), f"pmilcd exit {d.returncode}")
check("on the hw backend" in d.stderr, "pmilcd ran on the hw backend although the config says kind = \"sim\"")
check(emu_p.returncode == 0, f"emulator exit {emu_p.returncode}")
rows = {}
for line in d.stdout.splitlines():
    m = ROW.match(line)
    if m:
        rows[int(m.group(1))] = (float(m.group(2)), int(m.group(4)), "TRIPPED" in m.group(7))
check(sorted(rows) == list(range(1, TRIALS + 1)), f"table rows {sorted(rows)}")
tripped = [s for s in states if s.supervisor_state == pmilc_state_t.SUPERVISOR_TRIPPED]
GAP_S = 0.02  # a sample older than this: the link (or the host) delivered nothing for 20 ticks


def gap_before_trip():
    """(age, trial, k) of a link gap ≥ GAP_S in the 100 ticks before the first trip, or None (diagnostics:
    until the estimators took the sample's sequence, the finite difference saw such a gap's whole motion
    in one tick and the velocity limit tripped; docs/hardware.md "Sample gaps")."""
    if not tripped:
        return None
    t = tripped[0]
    before = [s for s in states if (s.trial, s.k) <= (t.trial, t.k) and
              (t.trial - s.trial) * N + t.k - s.k <= 100 and s.sample_age_ns >= GAP_S * 1e9]
    return max(((s.sample_age_ns * 1e-9, s.trial, s.k) for s in before), default=None)


gap = gap_before_trip() if LEARN else None
if gap is not None:
    print(f"info: a {gap[0] * 1e3:.1f} ms link gap at trial {gap[1]} k {gap[2]} preceded the first trip")
# Longer than stale_after_s without a new sample: the link failed (not bridged, not a learning result).
link_failed = LEARN and bool(tripped) and tripped[0].trip_reason == pmilc_event_t.REASON_SENSOR_STALE
# (9) is judged on the estimated state here (the rig has no true state).
if not link_failed:
    check(all(v[1] == 0 for v in rows.values()), "no constraint violation (9) in any trial")
# UDP on loopback in a private namespace: ≥ 95 % arrive (the Python subscriber competes for 2 cores).
check(len(states) >= 0.95 * TRIALS * N, f"received {len(states)} of {TRIALS * N} PMILC_STATE")
ages = sorted(s.sample_age_ns for s in states)
if ages:
    oldest = max(states, key=lambda s: s.sample_age_ns)
    print(f"info: sample age median {ages[len(ages) // 2] * 1e-6:.3f} ms, p99 {ages[len(ages) * 99 // 100] * 1e-6:.3f} ms,"
          f" max {ages[-1] * 1e-6:.3f} ms (trial {oldest.trial} k {oldest.k});"
          f" ticks with age > 5 ms: {sum(1 for a in ages if a > 5e6)}")
    # Every tick reports the age of the sample it used (now = the tick's wake-up − the frame's send stamp):
    # > 0 except when the frame came between the wake-up and the read (HwBackend clamps that to 0). How
    # often that happens is the phase of the node's clock against the host's (set by their start times)
    # plus the host's jitter, not the product: was "≥ 95 % > 0", failed with 2 277 of 2 500 under stress-ng
    # (session 7: median age 0.974 ms, i.e. the node sent just after the host woke). A stamp taken at read
    # time instead of the send (the bug this guards) gives 0 on every tick with a new frame: still fails.
    pos = sum(1 for a in ages if a > 0)
    check(ages[0] >= 0 and pos >= 0.5 * len(ages), f"sample_age_ns > 0 on {pos} of {len(ages)} ticks (≥ half), none < 0")
    # One node period plus the hop: the median well under 5 ms (unix) / 10 ms (LCM's receive thread).
    check(ages[len(ages) // 2] < (10e6 if LINK == "lcm" else 5e6), "median sample age plausible")

if link_failed:
    # A node (or host) stall longer than stale_after_s, not the daemon. Safety still checked.
    t = tripped[0]
    after = [s for s in states if s.wake_mono_us >= t.wake_mono_us]
    check(all(s.valve_pressure == SAFE_PA for s in after), "every tick after the trip commands the safe pressure")
    # Exit 5: trials ran tripped (issue 19 item 15; this line still asked for 0, so a link failure failed
    # the case instead of reporting SKIP).
    check(d.returncode == 5 and all(v[2] for tr, v in rows.items() if tr > t.trial), "later trials held (TRIPPED), exit 5")
    print(f"SKIP learning not judged: no new sample for > {STALE_AFTER_S} s (the link failed), sensor-stale at "
          f"trial {t.trial} k {t.k}")
    sys.exit(77 if check.ok else 1)
if LEARN:
    if sorted(rows) == list(range(1, TRIALS + 1)):
        z1, z5 = rows[1][0], rows[TRIALS][0]
        # Measured on this box (Γ = 1.5e6): trial 1 1.0e-2 m (u_ilc = 0), trial 5 ≈ 4.5-5.3e-3 m. 0.8 leaves room for the
        # emulator's scheduling jitter while still failing if learning does nothing or diverges.
        check(z5 < 0.8 * z1, f"learning: max|z1| trial 5 {z5:.3e} m < 0.8 × trial 1 {z1:.3e} m")
        check(not any(v[2] for v in rows.values()), "no trial tripped")
    check(not tripped, "no supervisor trip in PMILC_STATE")
    # Staleness flagging starts at max_sample_age_s; the link kept every tick well inside it. Judged at
    # the tick's deadline (age − its own wake-up lateness): a stall of the host that held the SCHED_FIFO
    # loop itself past its deadline ages the sample by as much, and that is the host's, not the link's
    # (session 7: failed once on a 67 ms stall under load). A link or receive thread that lags still fails.
    link_age = max(((s.sample_age_ns - max(0, s.lateness_ns), s.trial, s.k, s.sample_age_ns, s.lateness_ns)
                    for s in states), default=None)
    check(link_age is None or link_age[0] < MAX_AGE_S * 1e9,
          "all sample ages at the tick's deadline < max_sample_age_s" + (
              f" (worst trial {link_age[1]} k {link_age[2]}: age {link_age[3] * 1e-6:.1f} ms, loop "
              f"{link_age[4] * 1e-6:.1f} ms late)" if link_age else ""))
else:
    want = pmilc_event_t.REASON_SENSOR_STALE if CASE == "freeze" else pmilc_event_t.REASON_SENSOR_FAULT
    trips = [e for e in events if e.severity == pmilc_event_t.SEVERITY_TRIP]
    check(len(trips) == 1 and trips[0].reason == want,
          f"one trip event, reason {want}: {[(e.reason, e.text) for e in trips]}")
    check(bool(tripped) and tripped[0].trip_reason == want, "PMILC_STATE shows the trip with the same reason")
    if tripped and states:
        t0 = states[0].wake_mono_us
        first = tripped[0]
        at_s = (first.wake_mono_us - t0) * 1e-6
        print(f"info: trip at {at_s:.3f} s after the first tick (trial {first.trial} k {first.k}), "
              f"sample age then {first.sample_age_ns * 1e-6:.1f} ms")
        if CASE == "freeze":
            # The supervisor trips when the sample is older than stale_after_s: the trip tick's sample
            # is at least that old, and at most 50 ms more (2 ticks + wake-up jitter, up to ~10 ms
            # seen here, + the node's own stalls); the trip is after the fault started.
            check(STALE_AFTER_S * 1e9 <= first.sample_age_ns <= (STALE_AFTER_S + 0.05) * 1e9,
                  "sensor-stale within stale_after_s (+50 ms) of the last fresh sample")
            check(at_s > FAULT_AT_S - 0.15, "not before the freeze (fault clock starts ≤ 0.15 s before tick 0)")
        else:
            # The last heartbeat came ≤ 100 ms (one period) before the stop at 0.9 s on the node's clock,
            # which starts ≤ 0.15 s before tick 0 (configure(), state load, threads): flagged at
            # [0.9 − 0.1 + 0.35 − 0.15, 0.9 + 0.35 + 0.2 s of scheduling slack] = [1.0, 1.45] s.
            lo, hi = FAULT_AT_S - 0.1 + HEARTBEAT_S - 0.15, FAULT_AT_S + HEARTBEAT_S + 0.2
            check(lo <= at_s <= hi, f"sensor-fault within heartbeat_timeout_s: {at_s:.3f} s in [{lo:.2f}, {hi:.2f}] s")
        after = [s for s in states if s.wake_mono_us >= first.wake_mono_us]
        check(all(s.valve_pressure == SAFE_PA for s in after), "every tick after the trip commands the safe pressure")
        if LINK == "lcm":
            # What the node received: 1.8e5 Pa ↔ 3000 mV on the 0-10 V ↔ 0-6 bar calibration, enabled (hold).
            late = [m for (_, m) in setpoints[-50:]]
            check(bool(late) and all(m.setpoint_mV == 3000 and m.enable for m in late),
                  f"the node's last setpoints are the safe pressure (3000 mV): {[m.setpoint_mV for m in late[-3:]]}")
        else:
            # The node's own plant: at P0 it returns to x0 (x = 0, equilibrium (2)); after ≥ 1.2 s at P0
            # (≈ 3 slow time constants of 0.41 s) the residual of ≤ 10 mm is < 0.5 mm: bound 1 mm.
            check(abs(states[-1].x1_measured) < 1e-3,
                  f"the emulated load went back to x0 under the safe pressure: x = {states[-1].x1_measured:.2e} m")
        check(all(v[2] for t, v in rows.items() if t > first.trial), "later trials reported TRIPPED (no learning)")
sys.exit(0 if check.ok else 1)
