"""Fault campaign of issue 7 through the real pmilcd binary (one ctest test per CASE).

usage: fault_campaign.py CASE PMILCD PYDIR SRCDIR WORK [SHIM]
Each case re-executes itself in a private network + mount namespace (`unshare -n -m`):
telemetry is read on udpm://239.255.76.67:7667?ttl=0 over the namespace's own loopback
only, and the read-only / disk-full cases mount inside it. Exit 77 (skip) where the
namespaces are refused. The table of sensor/valve faults is FAULTS below; the other cases
(overruns, read-only/full state dir, SIGKILL ×N, SIGTERM/SIGINT, wall-clock jump, LCM
garbage) have their own functions. docs/safety.md §5 lists the outcomes.
"""
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time

CASE, PMILCD, PYDIR, SRC, WORK = sys.argv[1:6]
SHIM = sys.argv[6] if len(sys.argv) > 6 else ""
URL = "udpm://239.255.76.67:7667?ttl=0"
SAFE_PA = 1.8e5  # supervisor.safe_pressure_Pa of short-trial.toml
N = 500          # ticks per trial of short-trial.toml (T = 0.5 s, dt = 1 ms)

if os.environ.get("PMILC_FAULTS_NS") != "1":
    if subprocess.run(["unshare", "-n", "-m", "true"], capture_output=True).returncode != 0:
        print("SKIP: cannot create network/mount namespaces (unshare -n -m needs CAP_SYS_ADMIN)")
        sys.exit(77)
    env = dict(os.environ, PMILC_FAULTS_NS="1")
    os.execvpe("unshare", ["unshare", "-n", "-m", sys.executable] + sys.argv, env)
for cmd in ("ip link set lo up", "ip link set lo multicast on", "ip route add 224.0.0.0/4 dev lo"):
    subprocess.run(cmd.split(), check=True)
sys.path.insert(0, PYDIR)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "python"))  # pmilc_tools
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from driver_util import TelemetryBus, check, fail  # noqa: E402
import lcm  # noqa: E402
from pmilc_lcm import pmilc_command_t, pmilc_event_t  # noqa: E402
import state_reader  # noqa: E402

BASE = open(os.path.join(SRC, "short-trial.toml")).read()
# The shipped default config (product rcilc, T = 2 s): cases that prove a default catches a fault.
DEFAULT_CFG = open(os.path.join(SRC, "..", "..", "configs", "default.toml")).read()




def edit(text, old, new):
    """Replaces one exact line fragment of short-trial.toml (fails loudly if it moved)."""
    if old not in text:
        fail(f"config fragment not found: {old!r}")
    return text.replace(old, new, 1)


def config(name, edits=(), faults=(), extra="", base=None):
    text = BASE if base is None else base
    for old, new in edits:
        text = edit(text, old, new)
    for kind, trial, start, dur, mag in faults:
        text += (f"\n[[faults]]\nkind = \"{kind}\"\ntrial = {trial}\nstart_s = {start}\n"
                 f"duration_s = {dur}\nmagnitude = {mag}\n")
    text += extra
    d = os.path.join(WORK, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    path = os.path.join(d, "config.toml")
    with open(path, "w") as f:
        f.write(text)
    return path, d


def Bus():
    return TelemetryBus(URL)


def rt_flags(rt=True):
    """["--realtime"] where SCHED_FIFO is permitted (probed with chrt), else []. Under load a SCHED_OTHER
    daemon stalled 22 ms and tripped sensor-stale (stale_after 20 ms) in trial 1, before the fault the
    case injects in trial 3 (issue 17, stress-ng --cpu 4 --io 2 --vm 1): that verdict was the host's.
    The overrun cases keep SCHED_OTHER (rt=False): their load is the point."""
    ok = rt and os.environ.get("PMILC_TEST_NO_RT") != "1" and \
        subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    return ["--realtime"] if ok else []


HOST_STALL = re.compile(r"supervisor trip: sensor-stale at .*stall: the loop woke ([0-9.]+) ms late")


def host_stall_ms(stderr, cfg):
    """The loop stall a sensor-stale trip names (trip_note), when it alone spans the stale window:
    the trip is the host's (a SCHED_FIFO 80 loop held off ≥ 20 ms under stress-ng: issue 17). Else None."""
    m = HOST_STALL.search(stderr)
    stale_ms = float(re.search(r"^stale_after_s = ([0-9.e-]+)", open(cfg).read(), re.M).group(1)) * 1e3
    return float(m.group(1)) if m and float(m.group(1)) >= stale_ms else None


def run_daemon(cfg, state, trials, timeout=60, env=None, rt=True):
    for attempt in range(1, 4):  # again (fresh state) only when the trip line names a host stall ≥ the window
        if attempt > 1:
            shutil.rmtree(state, ignore_errors=True)
        bus = Bus()
        r = subprocess.run([PMILCD, "--config", cfg, "--state-dir", state, "--trials", str(trials), "--lcm-url", URL]
                           + rt_flags(rt), capture_output=True, text=True, timeout=timeout, env=env)
        bus.close()
        stall = host_stall_ms(r.stderr, cfg)
        if stall is None or attempt == 3:
            return r, bus
        print(f"info: attempt {attempt}: sensor-stale after the loop itself woke {stall} ms late (the host): again")


def rows_of(msg):
    return [list(row) for row in msg.data]


def same_buffers(state_file, msg, what):
    st = state_reader.load(state_file)
    check(st["N"] == msg.n and st["C"] == msg.c, f"{what}: state file N×C = {st['N']}×{st['C']} as PMILC_BUFFERS")
    # Bit-exact: the file and the message are copies of the same doubles.
    check(st["data"] == rows_of(msg), f"{what}: state-file payload == PMILC_BUFFERS(trial {msg.trial}) bit for bit")
    return st


def commands_config(name, faults=()):
    """Config with PMILC_COMMAND enabled and its token file (0600, ours): (path, dir, token)."""
    tokfile = os.path.join(WORK, name + ".token")
    os.makedirs(WORK, exist_ok=True)
    token = "k3y-for-the-fault-campaign-0123456789"
    fd = os.open(tokfile, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.write(fd, token.encode())
    os.close(fd)
    os.chmod(tokfile, 0o600)
    cfg, d = config(name, [("enabled = false             # off by default", "enabled = true  # off by default"),
                           ('# token_file = "/etc/pmilc/command.token"', f'token_file = "{tokfile}"')], faults)
    return cfg, d, token


# ------------------------------------------------------------------ sensor / valve faults
# Each: 4 trials; the fault starts in trial 3 at k0 = 200 (0.2 s), so trials 1 and 2 are
# good and trial 2's learned buffers (PMILC_BUFFERS of trial 3) are the last good ones.
# The sim applies a sensor fault to the sample written at tick k0, read at k0 + 1: an
# exact, machine-independent 1 tick for value faults (NaN, range). Stale is wall-clock
# based: stale_after = 150 ms (50 ms tripped spuriously in a good trial once on this
# loaded 2-core box: a real 50 ms scheduling gap); deadlines are absolute and a tick never
# runs early, so at most 150 + 1 ticks pass before 150 ms have (+1 for the read order:
# bound 152); a stalled machine can only make it fewer ticks (bound 1).
K0 = 200
# 10 Hz reference (T = 0.1 s) with 1 mm amplitude: max|x_r2| = 0.001·2π·10 = 0.063 m/s < ks2.
FAST10 = [("frequency_Hz = 2.0", "frequency_Hz = 10.0"), ("T_s = 0.5 ", "T_s = 0.1 "),
          ("amplitude_m = 0.005 ", "amplitude_m = 0.001 "), ("offset_m = 0.005 ", "offset_m = 0.001 ")]
FD = [('kind = "plant-state"', 'kind = "finite-difference"')]  # the law sees the sensor
FAULTS = {
    "nan": dict(faults=[("sensor-nan", 3, 0.2, 0.05, 0.0)], reason=4, ticks=(1, 1)),
    "out_of_range": dict(faults=[("sensor-spike", 3, 0.2, 0.01, 0.5)], reason=5, ticks=(1, 1)),
    "dropout": dict(faults=[("sensor-dropout", 3, 0.2, 0.25, 0.0)], reason=6, ticks=(1, 152),
                    edits=[("stale_after_s = 0.2 ", "stale_after_s = 0.15 ")]),
    # Sensor faults the law only sees with a measured-velocity estimator ("finite-difference",
    # 1 ms FD): under "plant-state" (the sim's true state) they never reach the law.
    "spike_small": dict(faults=[("sensor-spike", 3, 0.2, 0.001, 0.003)], reason=2, ticks=(1, 1), edits=FD),
    # Stuck: samples keep arriving with new sequence numbers (nothing is stale) but the
    # position is bit-identical while the command moves: sensor-stuck once the value has
    # been frozen > stuck_after_s = 50 ms with a command span > 2e4 Pa (defaults). The frozen
    # value is the sample read at k0, so 50 ticks plus jitter (measured 50 and 51); a tick k0
    # late by L ms adds up to L ticks, a late tick later on can only make it fewer (bound 2..60). Under
    # "plant-state" the law never sees the sample (its command keeps moving); with
    # "finite-difference" it does (the old velocity-limit trip came only at unstick, 251).
    "stuck": dict(faults=[("sensor-stuck", 3, 0.2, 0.25, 0.0)], reason=12, ticks=(2, 60)),
    "stuck_fd": dict(faults=[("sensor-stuck", 3, 0.2, 0.25, 0.0)], reason=12, ticks=(2, 60), edits=FD),
    # A 30 ms sensor dropout (the sample repeated, its sequence held: a link gap) under the 1 ms FD,
    # well inside stale_after_s = 0.2 s: bridged by the estimator (v̂ held, the next sample differenced
    # over the 30 ticks). Before VelocityEstimator::update_sample: velocity-limit 31 ticks after k0, max|x2| 0.32 m/s.
    "dropout_fd_bridged": dict(faults=[("sensor-dropout", 3, 0.2, 0.03, 0.0)], reason="bridged", edits=FD),
    # 20 ticks of extra sensor delay: the sample steps back 20 ms of motion → FD velocity spike.
    "added_delay": dict(faults=[("added-delay", 3, 0.2, 0.25, 20)], reason=2, ticks=(1, 1), edits=FD),
    # Valve stuck at its k0 value: the sim's valve raises no flag; the law keeps deflating
    # while x1 creeps up and |x1 − x_r1| reaches 14.4 mm at k = 450 (measured). Caught by the
    # tracking-error check with tracking_error_max_m = 12 mm (trial 1 of PD-ILC from zero
    # peaks at exactly 10.0 mm = the reference's peak, legitimately) for > 20 ms: |z1| passes
    # 12 mm at k ≈ 415 (the sim is deterministic: the tick depends only on the model), so
    # bound 200..245 ticks after k0. The default bound 20 mm would NOT trip on this fault.
    "valve_stuck": dict(faults=[("valve-stuck", 3, 0.2, 0.25, 0.0)], reason=13, ticks=(200, 245),
                        edits=[("overrun_run_limit = 1000", "overrun_run_limit = 1000\ntracking_error_max_m = 0.012\n"
                                "tracking_window_s = 0.02")]),
    # With a pressure reading (sensor.pressure_sensor = true) and the defaults: the applied
    # pressure stays at ≈ 3.04e5 Pa while the command falls; |P − P_cmd| passes 1 bar at
    # k ≈ 264 (deterministic: the model alone), then 50 ms of window: valve-not-following
    # 115 ticks after k0 (measured); jitter or a late tick moves it a few ticks (bound 66..130).
    # Without a fault, with a 20 ms valve lag, 4 trials ran without this trip (measured).
    "valve_stuck_pressure": dict(faults=[("valve-stuck", 3, 0.2, 0.25, 0.0)], reason=14, ticks=(66, 130),
                                 edits=[("pressure_sensor = false", "pressure_sensor = true")]),
    # The same stuck valve under configs/default.toml (product rcilc, N = 2000, no pressure reading): its
    # tracking_error_max_m = 2.5 mm catches it: |z1| passes 2.5 mm at k ≈ 374, + 50 ms window → 224 ticks
    # after k0 (measured; the sim is deterministic, late ticks move it a few ticks: bound 200..260).
    "valve_stuck_shipped_default": dict(faults=[("valve-stuck", 3, 0.2, 0.25, 0.0)], reason=13, ticks=(200, 260),
                                        base=DEFAULT_CFG, n=2000),
    # The same stuck valve under the supervisor's built-in defaults (20 mm), no pressure reading: the gap that remains (no trip).
    "valve_stuck_default": dict(faults=[("valve-stuck", 3, 0.2, 0.25, 0.0)], reason=None),
}


def gap_case(name, spec, r, bus, state):
    check(not any(e.severity == pmilc_event_t.SEVERITY_TRIP for e in bus.events()), "no trip (documented gap)")
    tr = {t.trial: t for t in bus.trials()}
    check(tr[3].max_abs_z1 > tr[1].max_abs_z1 > tr[2].max_abs_z1,
          f"the fault shows in tracking: max|z1| trial 3 {tr[3].max_abs_z1:.2e} > trial 1 {tr[1].max_abs_z1:.2e} m")
    st = same_buffers(os.path.join(state, "learning.state"), bus.buffers()[5], "learned through the fault")
    check(st["trial"] == 4, f"state file = trial {st['trial']}: the faulty trial 3 was learned from")
    print(f"RESULT {name}: NO TRIP (gap); faulty trial learned; file = trial 4")


def bridged_case(name, bus, state):
    check(not any(e.severity == pmilc_event_t.SEVERITY_TRIP for e in bus.events()), "no trip: the gap was bridged")
    tr = {t.trial: t for t in bus.trials()}
    # Measured: max|x2| (estimated) of trial 3 0.067 m/s (the reference's peak velocity is 0.063); the
    # spike it replaces reached 0.32 m/s. 0.1 m/s: well under ks2 − margin2 = 0.17 m/s.
    check(tr[3].max_abs_x2 < 0.1, f"no velocity spike: max|x2| trial 3 {tr[3].max_abs_x2:.3f} m/s < 0.1 m/s")
    st = state_reader.load(os.path.join(state, "learning.state"))
    check(st["trial"] == 4, f"state file = trial {st['trial']}: every trial learned")
    print(f"RESULT {name}: NO TRIP (bridged); max|x2| trial 3 {tr[3].max_abs_x2:.3f} m/s; file = trial 4")


def fault_case(name):
    spec = FAULTS[name]
    cfg, d = config(name, spec.get("edits", []), spec["faults"], base=spec.get("base"))
    n = spec.get("n", N)  # ticks per trial of the base config
    state = os.path.join(d, "state")
    r, bus = run_daemon(cfg, state, 4)
    # Exit 5 when a trial ran tripped (issue 19 item 15: it used to be 0, as if every trial had done its job).
    want = 0 if spec["reason"] in (None, "bridged") else 5
    check(r.returncode == want and (want == 0 or "trials ran tripped" in r.stderr),
          f"daemon ran all 4 trials and exited {want} (got {r.returncode}: {r.stderr.strip()[-300:]})")
    if spec["reason"] is None:
        return gap_case(name, spec, r, bus, state)
    if spec["reason"] == "bridged":
        return bridged_case(name, bus, state)
    trips = [e for e in bus.events() if e.severity == pmilc_event_t.SEVERITY_TRIP]
    reason = spec["reason"]
    check(len(trips) == 1, f"one trip event published (got {[(e.reason, e.trial, e.k) for e in trips]})")
    e = trips[0]
    lo, hi = spec["ticks"]
    dk = e.k - K0
    check(e.reason == reason and e.trial == 3, f"trip reason {e.reason} (want {reason}) in trial {e.trial} (want 3)")
    check(lo <= dk <= hi, f"tripped {dk} ticks after the fault began (bound {lo}..{hi})")
    check(e.n_states > 0 and e.states[-1].trip_reason == reason and e.states[-1].k == e.k,
          f"event carries {e.n_states} ticks of history ending at the tripping tick")
    sts = bus.states()
    after = [s for s in sts if (s.trial, s.k) >= (3, e.k)]
    before = [s for s in sts if (s.trial, s.k) < (3, e.k)]
    check(len(after) > 0.9 * (2 * n - e.k) and all(s.valve_pressure == SAFE_PA and s.supervisor_state == 1 for s in after),
          f"all {len(after)} states from the trip on: valve_pressure = {SAFE_PA:.0f} Pa, supervisor tripped")
    check(before and all(s.supervisor_state == 0 for s in before), "no trip before the fault")
    bufs = bus.buffers()
    check(3 in bufs and 5 in bufs, f"PMILC_BUFFERS for trials 3 (last good) and 5 (after the run) seen ({sorted(bufs)})")
    st = same_buffers(os.path.join(state, "learning.state"), bufs[3], "last good")
    check(st["trial"] == 2, f"state file holds trial {st['trial']} (want 2, the last good trial)")
    check(bufs[5].data == bufs[3].data, "learning held after the trip: trial 5's buffers == trial 3's")
    check("supervisor trip:" in r.stderr, "trip reported on stderr")
    print(f"RESULT {name}: reason {e.reason} after {dk} ticks; valve {SAFE_PA:.0f} Pa; file = trial 2")



def explore(name, edits, faults, trials=4):
    """Not a test: prints what a fault does (used to choose the table's expectations)."""
    cfg, d = config("explore-" + name, edits, faults)
    r, bus = run_daemon(cfg, os.path.join(d, "state"), trials)
    print(name, "exit", r.returncode, r.stdout, r.stderr)
    for e in bus.events():
        print("event", e.reason, e.severity, e.trial, e.k, e.text)


# ------------------------------------------------------------------ overruns
def case_overrun_burst():
    # Reproducible overruns without loading a shared machine: a 10 µs period (T = 0.1 s at
    # 10 Hz, N = 10 000) that no non-RT Linux thread holds — clock_nanosleep alone wakes
    # ≥ 50 µs late (the default timer slack) — with overrun_run_limit = 5. The earliest
    # possible trip is k = 5 (five consecutive overruns counted before tick 5's check);
    # bound 5..50 ticks (a tick that happens to hold the period restarts the run).
    cfg, d = config("overrun", FAST10 + [("dt_s = 0.001 ", "dt_s = 0.00001 "),
                                ("overrun_run_limit = 1000", "overrun_run_limit = 5")])
    state = os.path.join(d, "state")
    r, bus = run_daemon(cfg, state, 1, rt=False)
    # Exit 5: the trial ran tripped (issue 19 item 15; it was 0).
    check(r.returncode == 5, f"exit 5 after the tripped trial ({r.returncode}: {r.stderr.strip()[-300:]})")
    trips = [e for e in bus.events() if e.severity == pmilc_event_t.SEVERITY_TRIP]
    check(len(trips) == 1 and trips[0].reason == pmilc_event_t.REASON_OVERRUN_RUN,
          f"one overrun-run trip event ({[(e.reason, e.k) for e in trips]})")
    k = trips[0].k
    check(5 <= k <= 50, f"tripped at k = {k} (bound 5..50)")
    after = [s for s in bus.states() if s.trial == 1 and s.k >= k]
    check(len(after) >= 100 and all(s.valve_pressure == SAFE_PA and s.supervisor_state == 1 for s in after),
          f"all {len(after)} published states from the trip on at {SAFE_PA:.0f} Pa (publisher may drop at 100 kHz)")
    # PMILC_BUFFERS here are 240 kB (fragmented) among 100 kHz states: the Python listener
    # may lose one; the file must then still be all zero (the independent truth here).
    bufs = bus.buffers()
    f = os.path.join(state, "learning.state")
    msg = bufs.get(1) or bufs.get(2)
    st = same_buffers(f, msg, "no good trial") if msg else state_reader.load(f)
    check(st["trial"] == 0 and all(v == 0.0 for row in st["data"] for v in row),
          "state file = trial 0, all zero (nothing was learned: no good trial)")
    print(f"RESULT overrun_burst: reason 10 at k = {k}")


def case_overrun_cpu_load():
    # Real CPU load: one busy-looping child per CPU (plain Python processes, same nice level
    # as the daemon, which runs without --realtime), two per CPU, overrun_run_limit = 3.
    # On a noisy 2-core VM nothing about WHEN (or whether) the loop overruns is guaranteed,
    # so the assertions are the invariants: the daemon runs its trials and exits 0; every
    # overrun it counts shows in the trial summaries; any trip is overrun-run, comes from a
    # run of ≥ 3 overruns and is followed only by safe-pressure states; a trial with a trip
    # is not learned and the file holds the last trial learned before it (== its
    # PMILC_BUFFERS bit for bit).
    # Measured here: load from trial 3 on gave 1-36 overruns and no run of 3 (CFS lets the
    # waking loop preempt the hogs); load from the start trips in trial 1 (the start-up
    # ticks are the vulnerable ones), so the load runs for the whole run.
    cfg, d = config("cpuload", [("overrun_run_limit = 1000", "overrun_run_limit = 3")])
    state = os.path.join(d, "state")
    f = os.path.join(state, "learning.state")
    bus = Bus()
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2 * (os.cpu_count() or 2))]
    try:
        time.sleep(0.2)
        p = start_daemon(cfg, state, ["--trials", "4"], rt=False)
        out, err = p.communicate(timeout=60)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    bus.close()
    # 0, or 5 if a trial ran tripped (issue 19 item 15): whether the load trips is not guaranteed.
    check(p.returncode in (0, 5) and (p.returncode == 0) == ("trials ran tripped" not in err),
          f"under load: ran 4 trials, exit 0 (5 if one tripped) ({p.returncode}: {err.strip()[-300:]})")
    tr = sorted(bus.trials(), key=lambda t: t.trial)
    check([t.trial for t in tr] == [1, 2, 3, 4], f"4 trial summaries ({[t.trial for t in tr]})")
    m = re.search(r"overruns (\d+)", out)
    total = int(m.group(1)) if m else -1
    # The last trial's boundary tick is counted after its summary went out: Σ may miss 1.
    check(0 <= total - sum(t.overruns for t in tr) <= 1, f"summary line overruns {total} == Σ per-trial overruns "
          f"{[t.overruns for t in tr]} (+ at most the final boundary tick)")
    trips = [e for e in bus.events() if e.severity == pmilc_event_t.SEVERITY_TRIP]
    check(len(trips) <= 1, f"at most one trip (latched; got {[(e.reason, e.trial, e.k) for e in trips]})")
    bufs = bus.buffers()
    if trips:
        e = trips[0]
        check(e.reason == pmilc_event_t.REASON_OVERRUN_RUN, f"the trip is overrun-run (reason {e.reason})")
        check(tr[e.trial - 1].overruns >= 3 or (e.trial > 1 and e.k < 3),
              f"trial {e.trial} counted {tr[e.trial - 1].overruns} overruns (≥ limit 3)")
        after = [x for x in bus.states() if (x.trial, x.k) >= (e.trial, e.k)]
        check(all(x.valve_pressure == SAFE_PA and x.supervisor_state == 1 for x in after),
              f"all {len(after)} states from the trip on at {SAFE_PA:.0f} Pa, tripped")
        st = state_reader.load(f)
        check(st["trial"] == e.trial - 1, f"file = trial {st['trial']}: the last trial before the tripped trial {e.trial}")
        if e.trial in bufs:
            same_buffers(f, bufs[e.trial], "last good")
        outcome = f"tripped overrun-run in trial {e.trial} at k = {e.k}; file = trial {st['trial']}"
    else:
        st = same_buffers(f, bufs[5], "no trip") if 5 in bufs else state_reader.load(f)
        check(st["trial"] == 4, f"no trip: every trial learned, file = trial {st['trial']}")
        outcome = "no overrun run reached the limit (no trip); file = trial 4"
    print(f"RESULT overrun_cpu_load: {total} overruns {[t.overruns for t in tr]}; {outcome}")


def case_trip_reset_not_learned():
    # A trip mid-trial 3 (1 tick of NaN at k0), then an operator reset (PMILC_COMMAND) while
    # trial 3 still runs: the rest of trial 3 runs un-tripped, yet trial 3 must NOT be learned
    # (it was tripped at some tick); trial 4 reads trial 2's buffers and is learned again.
    cfg, d, token = commands_config("tripreset", [("sensor-nan", 3, 0.2, 0.001, 0.0)])
    state = os.path.join(d, "state")
    bus = Bus()
    p = start_daemon(cfg, state, ["--trials", "5", "--quiet"])
    from pmilc_tools.command_sender import Sender
    tx = Sender(token.encode(), URL)  # signed (issue 19 item 1: docs/lcm.md "Commands")
    deadline, sent = time.monotonic() + 20, False
    while time.monotonic() < deadline and not sent:
        if any(pmilc_event_t.decode(x).severity == pmilc_event_t.SEVERITY_TRIP for x in list(bus.raw["PMILC_EVENT"])):
            tx.send(pmilc_command_t.COMMAND_RESET_TRIP)
            sent = True
        time.sleep(0.005)
    out, err = p.communicate(timeout=30)
    bus.close()
    check(sent, "saw the trip event and sent a reset")
    # Exit 5: trial 3 ran tripped (issue 19 item 15), although it was reset inside the trial.
    check(p.returncode == 5 and "1 of 5 trials ran tripped" in err, f"exit 5 after 5 trials ({p.returncode}: {err.strip()[-200:]})")
    trips = [e for e in bus.events() if e.severity == pmilc_event_t.SEVERITY_TRIP]
    check(len(trips) == 1 and trips[0].trial == 3 and trips[0].reason == 4, f"one NaN trip in trial 3 "
          f"({[(e.reason, e.trial, e.k) for e in trips]})")
    sts = [x for x in bus.states() if x.trial == 3]
    resumed = [x.k for x in sts if x.k > trips[0].k and x.supervisor_state == 0]
    check(resumed and max(resumed) == N - 1, f"reset inside trial 3: un-tripped again from k = {min(resumed) if resumed else None}")
    bufs = bus.buffers()
    check(all(t in bufs for t in (3, 4, 5, 6)), f"PMILC_BUFFERS 3..6 seen ({sorted(bufs)})")
    check(bufs[4].data == bufs[3].data, "trial 3 (tripped, then reset) was NOT learned: trial 4 reads trial 2's buffers")
    check(bufs[5].data != bufs[4].data, "trial 4 (clean) was learned")
    st = same_buffers(os.path.join(state, "learning.state"), bufs[6], "end of run")
    check(st["trial"] == 5, f"file = trial {st['trial']} (5: the last clean trial)")
    print(f"RESULT trip_reset_not_learned: trip k = {trips[0].k}, reset from k = {min(resumed)}; trial 3 not learned")


# ------------------------------------------------------------------ state directory faults
def start_daemon(cfg, state, extra=(), rt=True):
    return subprocess.Popen([PMILCD, "--config", cfg, "--state-dir", state, "--lcm-url", URL] + list(extra) + rt_flags(rt),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)


ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)\s*(.*)$")


def wait_row(p, trial, rows, timeout=30.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if not line:
            break
        m = ROW.match(line)
        if m:
            rows[int(m.group(1))] = (float(m.group(2)), m.group(7).strip())
            if int(m.group(1)) == trial:
                return
    p.kill()
    fail(f"no table row for trial {trial} (saw {rows})")


def wait_file_trial(path, trial, timeout=20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if state_reader.load(path)["trial"] >= trial:
                return
        except (OSError, state_reader.StateError):
            pass
        time.sleep(0.01)
    fail(f"state file never reached trial {trial}")


def case_state_readonly():
    # The state directory becomes read-only (a read-only bind mount in this mount namespace:
    # as root, permissions alone would not stop the write) right after trial 2 was saved,
    # writable again after trial 4's boundary; then SIGTERM.
    cfg, d = config("readonly")
    state = os.path.join(d, "state")
    os.makedirs(state, mode=0o700)
    subprocess.run(["mount", "--bind", state, state], check=True)
    f = os.path.join(state, "learning.state")
    bus = Bus()
    p = start_daemon(cfg, state)
    rows = {}
    wait_file_trial(f, 2)
    subprocess.run(["mount", "-o", "remount,bind,ro", state, state], check=True)
    t_ro = time.monotonic()
    wait_row(p, 4, rows)
    check(time.monotonic() - t_ro < 2.4, "trials 3 and 4 ended while read-only")
    st = state_reader.load(f)
    mid = st
    check(st["trial"] == 2, f"read-only: the file on disk is still trial 2 (is {st['trial']}) and loads")
    leftovers = [n for n in os.listdir(state) if n != "learning.state"]
    check(not leftovers, f"no temp or partial files ({leftovers})")
    subprocess.run(["mount", "-o", "remount,bind,rw", state, state], check=True)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=20)
    bus.close()
    subprocess.run(["umount", state], check=False)
    # Exit 4 (issue 19 item 7): the run's saves failed for a while; before, it exited 0 as if all was kept.
    check(p.returncode == 4 and "state saves failed (exit 4)" in err, f"SIGTERM: exit 4, saves failed ({p.returncode})")
    fails = [e for e in bus.events() if e.reason == pmilc_event_t.REASON_STATE_SAVE_FAILED]
    # Trial 3's save (at the 3→4 boundary) always meets the read-only mount; trial 4's is made after row 4
    # is printed, i.e. it races with the remount below (measured: lost under -j3 load), so ≥ 1, one line each.
    check(len(fails) >= 1 and all("Read-only" in e.text or "read-only" in e.text for e in fails),
          f"{len(fails)} state-save-failed events, naming the read-only file system: {fails[0].text if fails else ''}")
    check(err.count("state not saved") == len(fails), "each failed save is one warning line on stderr")
    check(rows[3][1] == "" and rows[4][1] == "", "trials 3 and 4 learned (no TRIPPED/paused note)")
    bufs = bus.buffers()
    same_buffers(os.path.join(state, "learning.state"), bufs[max(bufs)], "after the disk came back")
    m = re.search(r"state \S+ \(trial (\d+)\)", out)
    final = state_reader.load(f)
    check(m and int(m.group(1)) == final["trial"] >= 4,
          f"stop saved the in-memory learning: file = trial {final['trial']} (summary {m.group(0) if m else out})")
    check(rows_of(bufs[3]) == mid["data"] and rows_of(bufs[5]) != rows_of(bufs[3]),
          "learning continued in memory during the read-only trials (trial 5 reads new buffers)")
    print(f"RESULT state_readonly: {len(fails)} save-failed events, file kept trial 2, stop saved trial {final['trial']}")


def case_state_disk_full():
    # "Disk full": the state directory is a 16 KiB tmpfs (4 pages). The file of this config
    # is 80 + 500·3·8 = 12 080 B (C = 3: u_ilc, θ̂1, θ̂2): the first save (trial 1) takes 3
    # pages; every later save needs 3 more for the temp file beside the current one: ENOSPC.
    cfg, d = config("diskfull")
    state = os.path.join(d, "state")
    os.makedirs(state)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k,mode=0700", "tmpfs", state], check=True)
    r, bus = run_daemon(cfg, state, 4)
    f = os.path.join(state, "learning.state")
    leftovers = [n for n in os.listdir(state) if n != "learning.state"]
    st = state_reader.load(f)
    subprocess.run(["umount", state], check=False)
    # Exit 4 (issue 19 item 7): saves failed; before, it exited 0 with the file 3 trials behind.
    check(r.returncode == 4, f"exit 4, saves failed ({r.returncode}: {r.stderr.strip()[-200:]})")
    fails = [e for e in bus.events() if e.reason == pmilc_event_t.REASON_STATE_SAVE_FAILED]
    check(len(fails) >= 3 and all("space" in e.text for e in fails),
          f"{len(fails)} save-failed events naming ENOSPC ({fails[0].text if fails else ''})")
    bufs = bus.buffers()
    check(st["trial"] == 1 and st["data"] == rows_of(bufs[2]),
          f"file on disk = trial {st['trial']} (want 1, the last save that fitted) == PMILC_BUFFERS(2), loads")
    check(not leftovers, f"no temp file left ({leftovers})")
    check(rows_of(bufs[5]) != rows_of(bufs[2]), "learning continued in memory (trial 5's buffers differ from trial 2's)")
    print(f"RESULT state_disk_full: {len(fails)} save-failed events; file = trial 1, loadable")


# ------------------------------------------------------------------ signals
def case_sigkill_random():
    # SIGKILL after a random 50–400 ms, sequential runs resuming from the same directory,
    # T = 0.1 s (10 Hz reference) so a kill lands before, between or during trial-boundary
    # saves. After each kill the file (if any) must load and its trial index never go back.
    cfg, d = config("sigkill", FAST10)
    state = os.path.join(d, "state")
    f = os.path.join(state, "learning.state")
    rng = random.Random(7)
    budget, t0, runs, last, advanced = 75.0, time.monotonic(), 0, -1, 0
    while runs < 200 and time.monotonic() - t0 < budget:
        p = subprocess.Popen([PMILCD, "--config", cfg, "--state-dir", state, "--quiet"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(rng.uniform(0.05, 0.40))
        p.kill()
        _, err = p.communicate(timeout=10)
        runs += 1
        if p.returncode != -signal.SIGKILL:
            fail(f"run {runs}: exited {p.returncode} before the kill: {err.decode()[-300:]}")
        if not os.path.exists(f):
            check(last == -1, f"run {runs}: file disappeared")
            continue
        try:
            st = state_reader.load(f)
        except state_reader.StateError as e:
            fail(f"run {runs}: state file not loadable after SIGKILL: {e}")
        if st["trial"] < last:
            fail(f"run {runs}: trial index went back {last} -> {st['trial']}")
        advanced += st["trial"] > last
        last = st["trial"]
    check(runs >= 100, f"{runs} SIGKILL runs in {time.monotonic() - t0:.0f} s (budget {budget:.0f} s)")
    r = subprocess.run([PMILCD, "--config", cfg, "--state-dir", state, "--trials", "1", "--quiet"],
                       capture_output=True, text=True, timeout=30)
    check(r.returncode == 0 and "resumed from" in r.stderr, f"the daemon itself resumes from it: {r.stderr.strip()}")
    print(f"RESULT sigkill_random: {runs} runs, file loadable after each, index advanced in {advanced}, final trial {last}")


def signal_case(sig):
    cfg, d = config(sig.name.lower())
    state = os.path.join(d, "state")
    bus = Bus()
    p = start_daemon(cfg, state)
    rows = {}
    wait_row(p, 3, rows)
    time.sleep(0.2)  # mid-trial 4
    t = time.monotonic()
    p.send_signal(sig)
    out, err = p.communicate(timeout=20)
    dt = time.monotonic() - t
    bus.close()
    check(p.returncode == 0, f"{sig.name}: exit 0 (got {p.returncode}: {err.strip()[-200:]})")
    check(dt < 2.0, f"stopped {dt * 1000:.0f} ms after the signal (bound 2 s: pipes + final save on a loaded box)")
    m = re.search(r"pmilcd: stopped after (\d+) trials .* state (\S+) \(trial (\d+)\)", out)
    check(m is not None, f"final summary line ({out.strip().splitlines()[-1] if out.strip() else ''})")
    saved = int(m.group(3))
    bufs = bus.buffers()
    st = same_buffers(os.path.join(state, "learning.state"), bufs[saved + 1], "after the signal")
    check(st["trial"] == saved >= 3, f"file = trial {st['trial']}, the last complete trial")
    ev = bus.events()
    check(any(e.reason == pmilc_event_t.REASON_STOPPED for e in ev), "'pmilcd stopped' event published")
    check(not any(e.severity == pmilc_event_t.SEVERITY_TRIP for e in ev), "no trip")
    print(f"RESULT {sig.name}: exit 0 in {dt * 1000:.0f} ms, file = trial {saved}")


# ------------------------------------------------------------------ wall clock
def case_clock_jump():
    # The shim (clock_jump_shim.cpp, LD_PRELOAD) makes CLOCK_REALTIME (clock_gettime,
    # gettimeofday, time) jump +1 h 0.6 s after start and −2 h at 1.2 s, and records
    # the clock ids passed to clock_nanosleep/clock_gettime. The loop must sleep only on
    # CLOCK_MONOTONIC and its ticks must stay 1 ms apart through both jumps.
    if not SHIM:
        fail("no shim path")
    cfg, d = config("clockjump")
    state = os.path.join(d, "state")
    log = os.path.join(d, "shim.log")
    env = dict(os.environ, LD_PRELOAD=SHIM, PMILC_CLOCK_SHIM_LOG=log)
    t = time.monotonic()
    r, bus = run_daemon(cfg, state, 4, env=env)
    wall = time.monotonic() - t
    check(r.returncode == 0, f"exit 0 ({r.returncode}: {r.stderr.strip()[-200:]})")
    shim = dict(line.split("=", 1) for line in open(log).read().split())
    print("shim:", shim)
    check(shim.get("jumps") == "2", "both wall-clock jumps happened during the run")
    check(int(shim.get("nanosleep_monotonic", 0)) >= 1500 and int(shim.get("nanosleep_other", 0)) == 0,
          f"clock_nanosleep: {shim.get('nanosleep_monotonic')} × CLOCK_MONOTONIC, {shim.get('nanosleep_other')} × other")
    sts = sorted(bus.states(), key=lambda s: (s.trial, s.k))
    check(len(sts) >= 0.99 * 4 * N, f"{len(sts)} states of {4 * N}")
    gaps = [b.wake_mono_us - a.wake_mono_us for a, b in zip(sts, sts[1:]) if (b.trial - 1) * N + b.k == (a.trial - 1) * N + a.k + 1]
    check(max(gaps) < 50_000 and min(gaps) > 0, f"consecutive ticks {min(gaps)}..{max(gaps)} µs apart (bound 0 < Δ < 50 ms: a jump of ±1 h would show)")
    check(1.9 < wall < 8.0, f"4 trials took {wall:.1f} s of monotonic time (2 s nominal)")
    check(len(bus.trials()) == 4, "4 trial summaries")
    print(f"RESULT clock_jump: only CLOCK_MONOTONIC sleeps; ticks {min(gaps)}..{max(gaps)} µs through ±1 h jumps")


# ------------------------------------------------------------------ LCM garbage
def case_lcm_garbage():
    # Commands enabled (secret file 0600); PMILC_COMMAND (the only channel the sim daemon
    # subscribes to) gets random bytes, wrong type hashes, every truncation of a valid
    # message, the old token-length attacks (now MAC failures), a wrong secret and unknown codes; then
    # one valid "save now". Sent 3 ms apart: loopback in the namespace loses nothing at that rate.
    cfg, d, token = commands_config("garbage")
    state = os.path.join(d, "state")
    bus = Bus()
    p = start_daemon(cfg, state, ["--trials", "5", "--quiet"])
    time.sleep(0.4)
    tx = lcm.LCM(URL)
    rng = random.Random(11)
    from pmilc_tools.command_sender import Sender
    signer, wrong = Sender(token.encode(), URL), Sender(token[:-1].encode() + b"x", URL)
    good = signer.message(pmilc_command_t.COMMAND_SAVE_NOW)
    bad = []
    for n in (0, 1, 7, 8, 9, 16, 64, 300, 1000):
        bad += [bytes(rng.getrandbits(8) for _ in range(n)) for _ in range(4)]
    for i in range(8):  # wrong type hash, right body
        h = bytearray(good)
        h[i] ^= 0x5A
        bad.append(bytes(h))
    bad += [good[:n] for n in range(len(good))]  # every truncation
    for length in (0x7FFFFFFF, -0x80000000, -1, 0, len(token) + 100):
        h = bytearray(good)
        h[17:21] = length.to_bytes(4, "big", signed=True)  # hash 8 + utime 8 + command 1
        bad.append(bytes(h))
    bad += [wrong.message(pmilc_command_t.COMMAND_SAVE_NOW), signer.message(42), signer.message(-1), signer.message(0)]
    for b in bad:
        tx.publish("PMILC_COMMAND", b)
        time.sleep(0.003)
    tx.publish("PMILC_COMMAND", good)
    out, err = p.communicate(timeout=30)
    bus.close()
    check(p.returncode == 0, f"daemon ran its 5 trials and exited 0 ({p.returncode}: {err.strip()[-200:]})")
    ev = bus.events()
    rej = [e for e in ev if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED]
    counts = [int(re.search(r"rejected so far: (\d+)", e.text).group(1)) for e in rej]
    # Issue 19 item 12: one summary event per second at most (was: one per message, which let a
    # flood raise the loop's overruns), each with the running total; every message still counted.
    check(counts and counts[-1] >= 0.99 * len(bad) and counts[-1] <= len(bad),
          f"rejected so far {counts[-1] if counts else 0} of {len(bad)} bad messages (≥ 99 %: loopback UDP)")
    check(counts == sorted(counts) and 1 <= len(rej) <= 3, f"{len(rej)} summary events over the ≈ 0.4 s burst, totals rising {counts}")
    since = [int(re.match(r"(\d+) command", e.text).group(1)) for e in rej]
    check(sum(since) == counts[-1], f"the per-summary counts {since} add up to the total {counts[-1]}")
    check("command accepted: save now" in err, "a valid command afterwards is still accepted")
    check(len(bus.trials()) == 5 and not any(e.severity == pmilc_event_t.SEVERITY_TRIP for e in ev),
          "5 trial summaries, no trip")
    print(f"RESULT lcm_garbage: {len(bad)} bad messages, {len(rej)} rejected+counted, valid command accepted")


# ------------------------------------------------------------------ dispatch
CASES = {f"fault_{n}": (lambda n=n: fault_case(n)) for n in FAULTS}
CASES.update(overrun_burst=case_overrun_burst, overrun_cpu_load=case_overrun_cpu_load,
             trip_reset_not_learned=case_trip_reset_not_learned, state_readonly=case_state_readonly,
             state_disk_full=case_state_disk_full, sigkill_random=case_sigkill_random,
             sigterm=lambda: signal_case(signal.SIGTERM), sigint=lambda: signal_case(signal.SIGINT),
             clock_jump=case_clock_jump, lcm_garbage=case_lcm_garbage)

if __name__ == "__main__":
    if CASE not in CASES and CASE != "explore":
        fail(f"unknown case {CASE}; known: {sorted(CASES)}")
    if CASE == "explore":  # not a ctest case: EXPLORE="[(name, edits, faults), …]"
        for args in eval(os.environ["EXPLORE"], {"FD": FD}):
            explore(*args)
        sys.exit(0)
    CASES[CASE]()
