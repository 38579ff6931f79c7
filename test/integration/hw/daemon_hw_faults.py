"""Hardware-path faults through the real processes (issue 7): pmilcd --backend hw ↔ pmilc-rig.

usage: daemon_hw_faults.py CASE PMILCD PYTHON CONFIG WORK
Re-executes itself in a private network namespace (`unshare -n`; exit 77 where refused): the
daemon's telemetry and, for lcm_garbage, the I/O node's LCM channels stay on its loopback
(udpm://239.255.76.67:7667?ttl=0). Scenario daemon-hw.toml: PD-ILC, T = 0.5 s (N = 500), 4 trials.
The emulator's fault clock starts at the first valid setpoint (in configure(); 0.1-0.3 s before
tick 0 on the loaded box), so a fault at 1.25 s on that clock lands in trial 2 or 3: the test
finds the trial from the fault's onset, which the emulator prints on CLOCK_MONOTONIC (the clock
of PMILC_STATE.wake_mono_us), requires it ≥ 2 (a good trial before it) and counts ticks to the trip.

  reject        the node rejects every setpoint for 0.3 s (reject-setpoints: corrupted on the way,
                bad_checksum, SETPOINT_REJECTED in the next SENSOR frame) → sensor-fault trip
  duplicate     every SENSOR frame twice for 1 s: each copy a sequence_repeat, never a sample; no trip
  reorder_burst SENSOR frames swapped in pairs for 20 ms: per pair the newer frame is a sample after a
                one-frame gap and the late one a sequence_old (never a sample, no resync): exactly
                `pairs` old frames, no sample lost beyond them; no trip
  reorder_long  swapped for 0.5 s: the same for ~250 pairs; samples keep flowing (every 2 ms), no trip
  valve_disable / echo_stall / node_init / seq_skip / restart (issue 19 item 2): the node reports
                VALVE_ENABLED = 0, stops applying (SETPOINT_SEQ_ECHO frozen), says NODE_STATE INIT, strides its
                SEQ by 50, or reboots → valve-disabled / setpoint-not-applied / node-not-running /
                sequence-implausible / node-restart, each within NODE_WORD_BOUND ticks
  lcm_garbage   link = "lcm": ~1 garbage message / 3 ms on PMILC_IO_SENSOR and PMILC_IO_HEARTBEAT
                (random bytes, wrong type hash, every truncation, valid type with out-of-range
                fields) from 0.3 s to the end: each one a link error, never a sample, no trip; then
                the real SENSOR stream stops (drop@1.75, trial 4) → sensor-stale trip, the
                garbage does not keep it alive
Every trip case also asserts: one trip event with the reason, its history ends at the tripping
tick; every later PMILC_STATE commands the safe pressure; the state file holds the last good
trial, bit-equal to the PMILC_BUFFERS the next trial read; learning held; all 4 trials run, exit 0.
"""
import ast
import math
import os
import random
import re
import select
import subprocess
import sys
import threading
import time

CASE, PMILCD, PY, CONFIG, WORK = sys.argv[1:6]
URL = "udpm://239.255.76.67:7667?ttl=0"  # only ever inside the test's network namespace
if os.environ.get("PMILC_HWF_NS") != "1":
    if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        print("SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)")
        sys.exit(77)
    os.execvpe("unshare", ["unshare", "-n", sys.executable] + sys.argv, dict(os.environ, PMILC_HWF_NS="1"))
for cmd in ("ip link set lo up", "ip link set lo multicast on", "ip route add 224.0.0.0/4 dev lo"):
    subprocess.run(cmd.split(), check=True)
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "faults"))
sys.path.insert(0, HERE)
import lcm  # noqa: E402
from hw_case_common import Checks, prepare, realtime_allowed, rt_prefix, start_emulator, stop_emulator  # noqa: E402
import state_reader  # noqa: E402  (independent reader of the state file format)
from pmilc_lcm import pmilc_buffers_t, pmilc_event_t, pmilc_state_t, pmilc_trial_t  # noqa: E402

TRIALS, N, DT = 4, 500, 1e-3
STALE_AFTER_S, SAFE_PA = 0.2, 1.8e5  # as in daemon-hw.toml
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)(.*)$")
CASES = {  # emulator faults, link, expected trip reason (None: no trip), trip tick bound after the onset
    "reject": (["reject-setpoints@1.25+0.3"], "unix", pmilc_event_t.REASON_SENSOR_FAULT),
    "duplicate": (["duplicate@0.3+1.0"], "unix", None),
    "reorder_burst": (["reorder@1.25+0.02"], "unix", None),
    "reorder_long": (["reorder@1.25+0.5"], "unix", None),
    "lcm_garbage": (["drop@1.75"], "lcm", pmilc_event_t.REASON_SENSOR_STALE),
    # The node's own word (issue 19 item 2): each its own reason, within the bound below.
    "valve_disable": (["valve-disable@1.25"], "unix", pmilc_event_t.REASON_VALVE_DISABLED),
    "echo_stall": (["echo-stall@1.25"], "unix", pmilc_event_t.REASON_SETPOINT_NOT_APPLIED),
    "node_init": (["node-init@1.25"], "unix", pmilc_event_t.REASON_NODE_NOT_RUNNING),
    "seq_skip": (["seq-skip@1.25:50"], "unix", pmilc_event_t.REASON_SEQUENCE_IMPLAUSIBLE),
    "restart": (["restart@1.25"], "unix", pmilc_event_t.REASON_NODE_RESTART),
}
# Ticks from the onset to the trip: the node's next SENSOR frame (≤ 1 node tick) read by the next host tick
# (≤ 1 tick) + 7 ticks of Python scheduling slack; echo_stall also waits node_response_s (0.2 s in daemon-hw.toml); node_init the
# next heartbeat (≤ 100 ms); restart the kSeqRestartRun = 8 frames the tracker needs to tell it from reordering.
NODE_WORD_BOUND = {"valve_disable": 10, "echo_stall": 250, "node_init": 110, "seq_skip": 10, "restart": 20}
FAULTS, LINK, REASON = CASES[CASE]
check = Checks()
cfg, sock = prepare(CONFIG, WORK, LINK)
state_dir = os.path.join(WORK, "state")

# --- telemetry subscriber (a thread; raw bytes, decoded after the run) ------------------
CHANNELS = ("PMILC_STATE", "PMILC_EVENT", "PMILC_BUFFERS", "PMILC_TRIAL", "PMILC_IO_SETPOINT")
raw = {c: [] for c in CHANNELS}
lc = lcm.LCM(URL + "&recv_buf_size=4194304")  # ≈ 6 s of backlog: a loaded host must not make it lose telemetry
for c in CHANNELS:
    lc.subscribe(c, lambda ch, d: raw[ch].append(d)).set_queue_capacity(100_000)  # liblcm default 30: lost when starved
stop = threading.Event()


def pump():
    while not stop.is_set():
        if select.select([lc.fileno()], [], [], 0.05)[0]:
            lc.handle()


threading.Thread(target=pump, daemon=True).start()


# --- LCM garbage for the hw backend's own channels ---------------------------------------
def garbage_messages():
    """(channel, bytes) list: nothing here may become a sample or a heartbeat."""
    from pmilc_io import pmilc_io_heartbeat_t, pmilc_io_sensor_t, pmilc_io_setpoint_t
    rng = random.Random(7)
    sens, hb = pmilc_io_sensor_t(), pmilc_io_heartbeat_t()
    sens.position_adc, sens.seq, hb.node_state, hb.uptime_ms, hb.seq = 32768, 1, 2, 1000, 1
    out = []
    for ch in ("PMILC_IO_SENSOR", "PMILC_IO_HEARTBEAT"):
        out += [(ch, bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))) for _ in range(40)]
        out += [(ch, m.encode()) for m in (pmilc_io_setpoint_t(), pmilc_state_t(), pmilc_trial_t())]  # wrong hash
    out += [("PMILC_IO_SENSOR", hb.encode()), ("PMILC_IO_HEARTBEAT", sens.encode())]  # each other's type
    out += [("PMILC_IO_SENSOR", sens.encode()[:n]) for n in range(len(sens.encode()))]  # every truncation
    out += [("PMILC_IO_HEARTBEAT", hb.encode()[:n]) for n in range(len(hb.encode()))]
    for field, values in (("position_adc", (-1, 65536, 2**31 - 1, -2**31)), ("pressure_adc", (-1, 65536)),
                          ("seq", (-1, 256, 32767, -32768)), ("setpoint_seq_echo", (-1, 256))):
        for v in values:
            m = pmilc_io_sensor_t.decode(sens.encode())
            setattr(m, field, v)
            out.append(("PMILC_IO_SENSOR", m.encode()))
    for field, values in (("node_state", (-1, 4, 99, 32767)), ("uptime_ms", (-1, 2**32, 2**63 - 1)),
                          ("seq", (-1, 256))):
        for v in values:
            m = pmilc_io_heartbeat_t.decode(hb.encode())
            setattr(m, field, v)
            out.append(("PMILC_IO_HEARTBEAT", m.encode()))
    rng.shuffle(out)
    return out


garbage_sent = [0]


def spray(done: threading.Event):
    msgs, pub, i = garbage_messages(), lcm.LCM(URL), 0
    time.sleep(0.3)
    while not done.is_set():
        ch, data = msgs[i % len(msgs)]
        pub.publish(ch, data)
        garbage_sent[0] += 1
        i += 1
        time.sleep(0.003)


# --- emulator, then the daemon ------------------------------------------------------------
emu_p = start_emulator(PY, LINK, sock, URL, FAULTS)
daemon_done = threading.Event()
sprayer = threading.Thread(target=spray, args=(daemon_done,), daemon=True) if CASE == "lcm_garbage" else None
if sprayer:
    sprayer.start()
# As on a rig (and as daemon_hw_cases.py): pmilcd --realtime with its other threads at SCHED_FIFO 60 and
# the emulator at 70 where allowed, so a loaded CI host does not turn these tick bounds into scheduling noise.
d = subprocess.run(rt_prefix(60) + [PMILCD] + (["--realtime"] if realtime_allowed() else []) +
                   ["--config", cfg, "--backend", "hw", "--trials", str(TRIALS), "--lcm-url", URL,
                    "--state-dir", state_dir], capture_output=True, text=True, timeout=60)
daemon_done.set()
if sprayer:
    sprayer.join()
emu_out = stop_emulator(emu_p, LINK)
time.sleep(0.3)  # the last datagrams
stop.set()
print(d.stdout + d.stderr + emu_out)

states = [pmilc_state_t.decode(x) for x in raw["PMILC_STATE"]]
events = [pmilc_event_t.decode(x) for x in raw["PMILC_EVENT"]]
bufs = {b.trial: b for b in (pmilc_buffers_t.decode(x) for x in raw["PMILC_BUFFERS"])}
trial_msgs = {t.trial: t for t in (pmilc_trial_t.decode(x) for x in raw["PMILC_TRIAL"])}
counters = {}
m = re.search(r"^pmilcd: hw link: (.*)$", d.stderr, flags=re.M)
if m:
    counters = {k: int(v) for k, v in (kv.split("=") for kv in m.group(1).split())}
emu_stats = {}
m = re.search(r"^pmilc-rig: \d+ ticks, (\{.*\})$", emu_out, flags=re.M)
if m:
    emu_stats = ast.literal_eval(m.group(1))  # the emulator prints dict(Counter): str → int
onset = {k: float(v) for k, v in re.findall(r"^pmilc-rig: fault (\S+) began at monotonic (\S+) s$", emu_out, flags=re.M)}
rows = {}
for line in d.stdout.splitlines():
    r = ROW.match(line)
    if r:
        rows[int(r.group(1))] = (float(r.group(2)), "TRIPPED" in r.group(7))

# Exit 5 when a trial ran tripped (issue 19 item 15; it was 0).
check(d.returncode == (5 if REASON is not None else 0), f"pmilcd exit {d.returncode} (kept running, no crash)")
check(emu_p.returncode == 0, f"emulator exit {emu_p.returncode}")
check(sorted(rows) == list(range(1, TRIALS + 1)), f"all {TRIALS} trials ran: table rows {sorted(rows)}")
check(bool(counters), f"link counters on stderr: {counters}")
stopped = [e for e in events if e.reason == pmilc_event_t.REASON_STOPPED]
check(len(stopped) == 1 and "hw link: samples=" in stopped[0].text, "the stop event carries the link counters")
check(len(states) >= 0.9 * TRIALS * N, f"received {len(states)} of {TRIALS * N} PMILC_STATE")
trips = [e for e in events if e.severity == pmilc_event_t.SEVERITY_TRIP]
fault_kind = FAULTS[0].split("@")[0]
t_on = onset.get(fault_kind)
check(t_on is not None, f"emulator reported the onset of {fault_kind}")
fault_state = next((s for s in states if t_on is not None and s.wake_mono_us * 1e-6 >= t_on), None)

if REASON is None:
    check(not trips, f"no trip ({[(e.reason, e.text) for e in trips]})")
    check(not any(v[1] for v in rows.values()), "no trial reported TRIPPED")
    if sorted(rows) == list(range(1, TRIALS + 1)):
        # Learning is not disturbed (daemon_hw_cases.py's learn bound; measured trial 4 ≈ 0.3-0.5 × trial 1).
        check(rows[TRIALS][0] < 0.8 * rows[1][0], f"learning: max|z1| trial {TRIALS} {rows[TRIALS][0]:.2e} m < 0.8 × "
                                                  f"trial 1 {rows[1][0]:.2e} m")
    if CASE == "duplicate":
        dup = emu_stats.get("duplicated", 0)
        # Exact: the unix seqpacket link loses nothing; every copy is a repeat, never a new sample.
        check(dup > 500 and counters.get("sequence_repeat") == dup,
              f"every copy rejected as sequence_repeat: {counters.get('sequence_repeat')} == {dup} duplicated")
        check(counters.get("sequence_gap", -1) <= emu_stats.get("send_failed", 0),
              f"no gap beyond the node's failed sends ({counters.get('sequence_gap')})")
    else:
        # Exact on the lossless unix link; a failed send (the node's socket full) can take one old frame or
        # add one gap each, so the bounds widen by the node's send_failed count (0 in every run measured).
        pairs, failed = emu_stats.get("reordered_pairs", 0), emu_stats.get("send_failed", 0)
        old, gaps, missed = (counters.get(k, -1) for k in ("sequence_old", "sequence_gap", "frames_missed"))
        check(pairs >= (5 if CASE == "reorder_burst" else 200), f"{pairs} pairs swapped")
        check(pairs - failed <= old <= pairs, f"sequence_old {old} = {pairs} swapped pairs (− ≤ {failed} failed sends)")
        check(pairs - failed <= gaps <= pairs + failed, f"sequence_gap {gaps} = one per pair ({pairs})")
        check(0 <= missed - old <= failed, f"no sample lost beyond the late frames: frames_missed {missed} − old {old}")
        check(counters.get("sequence_repeat", -1) == 0 and counters.get("sequence_restarts", -1) == 0,
              "nothing counted as a repeat or a node restart")
        # Samples keep flowing while swapped: a pair lands every 2 ms, so no tick's sample is older than
        # 2 node ticks + the node's Python scheduling stalls (measured max in the RESULT line; bound 20 ms).
        # The age is taken at the tick's deadline (age − its own wake-up lateness): a stall that held the
        # SCHED_FIFO loop itself ages the sample by as much and is the host's (session 7: 20.23 ms under
        # stress-ng, in a run whose loop woke 17.8 ms late once); a node or link that stops still fails.
        if t_on is not None:
            dur = float(FAULTS[0].split("+")[1])
            inside = [s for s in states if t_on <= s.wake_mono_us * 1e-6 <= t_on + dur]
            window = [s.sample_age_ns - max(0, s.lateness_ns) for s in inside]
            worst = max(window, default=-1)
            raw = max((s.sample_age_ns for s in inside), default=-1)
            print(f"info: RESULT {CASE}: {len(window)} ticks in the fault window, max sample age {raw * 1e-6:.2f} ms, "
                  f"{worst * 1e-6:.2f} ms at the tick's deadline")
            check(len(window) >= 0.9 * dur / DT and worst <= 20e6,
                  f"samples kept flowing: max sample age at the tick's deadline {worst * 1e-6:.2f} ms ≤ 20 ms over "
                  f"{len(window)} ticks")
else:
    check(len(trips) == 1 and trips[0].reason == REASON,
          f"one trip event, reason {REASON}: {[(e.reason, e.trial, e.k, e.text) for e in trips]}")
    tripped = [s for s in states if s.supervisor_state == pmilc_state_t.SUPERVISOR_TRIPPED]
    check(bool(tripped) and tripped[0].trip_reason == REASON, "PMILC_STATE shows the trip with the same reason")
    # The trial the fault began in (measured from its onset, not assumed: configure() and the state
    # load put 0.1-0.3 s between the fault clock's start and tick 0 on this loaded box).
    want_trial = fault_state.trial if fault_state is not None else -1
    check(2 <= want_trial <= TRIALS, f"the fault began in trial {want_trial} (≥ 2: a good trial before it)")
    if trips and tripped and fault_state is not None:
        e, first = trips[0], tripped[0]
        check(e.trial == want_trial and (first.trial, first.k) == (e.trial, e.k),
              f"trip in trial {e.trial} k {e.k} (want trial {want_trial})")
        check(e.n_states > 0 and e.states[-1].k == e.k and e.states[-1].trip_reason == REASON,
              f"event carries {e.n_states} ticks of history ending at the tripping tick")
        ticks = (e.trial - fault_state.trial) * N + e.k - fault_state.k
        late_s = first.wake_mono_us * 1e-6 - t_on
        print(f"info: RESULT {CASE}: reason {e.reason} {ticks} ticks ({late_s * 1e3:.1f} ms) after the fault began; "
              f"sample age then {first.sample_age_ns * 1e-6:.1f} ms")
        if CASE in NODE_WORD_BOUND:
            check(0 <= ticks <= NODE_WORD_BOUND[CASE], f"{CASE}: tripped within {NODE_WORD_BOUND[CASE]} ticks of the onset ({ticks})")
        elif CASE == "reject":
            # The next setpoint after the onset (≤ 1 tick) is rejected, flagged in the node's next SENSOR frame
            # (≤ 1 node tick), read by the next host tick (≤ 1 tick): 3 ticks; + 7 ticks of Python scheduling slack.
            check(0 <= ticks <= 10, f"sensor-fault within 10 ticks of the first rejected setpoint ({ticks})")
        else:
            # Stale: no new sample since the onset; the trip tick's sample is older than stale_after_s and at most
            # 50 ms more (2 ticks + wake-up jitter + the node's own stalls), as pmilcd_hw_unix_freeze.
            check(STALE_AFTER_S * 1e9 <= first.sample_age_ns <= (STALE_AFTER_S + 0.05) * 1e9,
                  f"sensor-stale within stale_after_s (+50 ms) of the last accepted sample")
            # The onset is when the emulator's fault began, but its last real frame may have gone out earlier if
            # the (Python) emulator or the VM stalled just before: the sample age above is the exact criterion;
            # here 60 ms of slack below (measured: 194.5 ms under -j2 load; 160.2 ms once in the ASan pass, a
            # ≈ 40 ms stall right before the onset; this VM shows host stalls of 8-250 ms, docs/performance.md).
            check(STALE_AFTER_S - 0.06 <= late_s <= STALE_AFTER_S + 0.05,
                  f"trip {late_s * 1e3:.1f} ms after the onset, in [{STALE_AFTER_S * 1e3 - 60:.0f}, {STALE_AFTER_S * 1e3 + 50:.0f}] ms")
        after = [s for s in states if s.wake_mono_us >= first.wake_mono_us]
        before = [s for s in states if s.wake_mono_us < first.wake_mono_us]
        check(all(s.valve_pressure == SAFE_PA and s.supervisor_state == 1 for s in after),
              f"all {len(after)} states from the trip on: valve_pressure = {SAFE_PA:.0f} Pa, tripped")
        check(before and all(s.supervisor_state == 0 for s in before), "no trip before the fault")
        good = want_trial - 1
        check(good + 1 in bufs and TRIALS + 1 in bufs, f"PMILC_BUFFERS of trials {good + 1} and {TRIALS + 1} seen")
        if good + 1 in bufs and TRIALS + 1 in bufs:
            st = state_reader.load(os.path.join(state_dir, "learning.state"))
            check(st["trial"] == good, f"state file holds trial {st['trial']} (want {good}, the last good one)")
            # Bit-exact: the file and the message are copies of the same doubles.
            check(st["data"] == [list(r) for r in bufs[good + 1].data],
                  f"state file == PMILC_BUFFERS(trial {good + 1}) bit for bit")
            check(bufs[TRIALS + 1].data == bufs[good + 1].data, "learning held after the trip")
        check(all(v[1] for t, v in rows.items() if t >= want_trial), "the tripped trials are reported TRIPPED")
        check("supervisor trip:" in d.stderr, "trip reported on stderr")
    if CASE == "reject":
        # 300 setpoints arrive in the 0.3 s window; the node judges them when it processes them, and its
        # Python loop stalls (measured 235): ≥ 100 shows the fault was real.
        check(emu_stats.get("rejected_bad_checksum", 0) >= 100,
              f"the node rejected the setpoints of the 0.3 s fault ({emu_stats.get('rejected_bad_checksum')})")
    if LINK == "unix" and tripped and CASE != "echo_stall":  # echo_stall: the node applies no setpoint, not even the safe one
        # The node's own plant at the safe pressure P0 returns to x0 (equilibrium (2)) with the slow mode
        # B/K ≈ 0.41 s: from ≤ 10 mm, |x| < 10 mm·exp(−t/0.41 s) + 0.5 mm, t = time since the trip.
        t_safe = (states[-1].wake_mono_us - tripped[0].wake_mono_us) * 1e-6
        bound = 0.010 * math.exp(-t_safe / 0.41) + 5e-4
        check(abs(states[-1].x1_measured) < bound, f"the emulated load returns to x0: x = {states[-1].x1_measured:.2e} m "
                                                   f"< {bound:.1e} m, {t_safe:.2f} s after the trip")

if CASE == "lcm_garbage":
    sent, le = garbage_sent[0], counters.get("link_errors", -1)
    # Every garbage message is one link error; UDP on the namespace's loopback may lose a few (≤ 5 %).
    # How many the sprayer (one per 3 ms, SCHED_OTHER) got out is the host's pace: > 300 idle, 185 under
    # stress-ng (issue 17; a catch-up schedule instead overflowed liblcm's 30-message queue in the daemon).
    # The claim needs every garbage message sent at least once.
    kinds = len(garbage_messages())
    check(sent >= kinds and 0.95 * sent <= le <= sent,
          f"link_errors {le} for {sent} garbage messages (each of the {kinds} at least once)")
    check(counters.get("sequence_gap", -1) <= 5, f"the real stream kept its sequence ({counters.get('sequence_gap')} gaps)")
    from pmilc_io import pmilc_io_setpoint_t
    late = [pmilc_io_setpoint_t.decode(x) for x in raw["PMILC_IO_SETPOINT"][-50:]]
    check(bool(late) and all(s.setpoint_mV == 3000 and s.enable for s in late),
          "the node's last setpoints are the safe pressure (3000 mV, hold)")
sys.exit(0 if check.ok else 1)
