"""pmilcd --realtime: the I/O threads run SCHED_FIFO realtime.io_priority, below the loop's priority
(run inside a network namespace: rt_threads.sh; issue 17 item 3).

usage: rt_threads_cases.py PMILCD PYTHON SIM_CONFIG HW_CONFIG WORK   (PYTHONPATH: pmilc_tools, pmilc_io)
Where SCHED_FIFO is permitted (probed with chrt): on the sim backend the loop thread (pmilc-loop) is
FIFO 80, the publisher, the telemetry/command receiver, state saving and the main thread FIFO 55 (the
config's io_priority); on the hw backend over LCM against pmilc-rig, the link's receive thread
(pmilc-hw-rx) is FIFO 55 too. Without CAP_SYS_NICE (setpriv, RLIMIT_RTPRIO 0), policy "ignore": one
"refused" line for the I/O threads, every thread SCHED_OTHER, the run completes. io_priority ≥ priority
is refused at start (exit 2, one line). Each check prints; any failure exits 1.
"""
import os
import re
import shutil
import subprocess
import sys
import time

PMILCD, PY, SIM_CONFIG, HW_CONFIG, WORK = sys.argv[1:6]
# A state file left by an earlier build's run (other settings) made the next run exit 2: start clean.
shutil.rmtree(WORK, ignore_errors=True)
os.makedirs(WORK)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "hw"))
from hw_case_common import Checks, prepare, realtime_allowed, start_emulator, stop_emulator  # noqa: E402

URL = "udpm://239.255.76.67:7667?ttl=0"  # only ever inside the test's network namespace
LOOP_PRIO, IO_PRIO = 80, 55
check = Checks()


def config(src, name, realtime):
    """A copy of src with its [realtime] table replaced by `realtime` (TOML lines)."""
    text = open(src).read()
    text = re.sub(r"^\[realtime\][^\[]*", "[realtime]\n" + realtime + "\n\n", text, flags=re.M)
    path = os.path.join(WORK, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def threads(pid):
    """{thread name: [(policy, priority), …]} of a running process, or None once it is gone."""
    out = {}
    try:
        for t in os.listdir(f"/proc/{pid}/task"):
            tid = int(t)
            name = open(f"/proc/{pid}/task/{t}/comm").read().strip()
            out.setdefault(name, []).append((os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority))
    except (FileNotFoundError, ProcessLookupError):
        return None
    return out


def run_sampled(cmd, want_names, timeout=60):
    """Starts cmd, samples its threads until every name in want_names was seen at once (or it exits).
    -> (returncode, stdout, stderr, the last complete sample or the last seen)."""
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen, deadline = None, time.monotonic() + timeout
    while p.poll() is None and time.monotonic() < deadline:
        s = threads(p.pid)
        if s and os.path.basename(os.readlink(f"/proc/{p.pid}/exe")) == "pmilcd":
            seen = s
            if want_names <= set(s) and s.get("pmilc-loop", [(None, 0)])[0][1] in (LOOP_PRIO, 0):
                break
        time.sleep(0.02)
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err, seen or {}


os.makedirs(WORK, exist_ok=True)
IO_NAMES = {"pmilcd", "pmilc-publish", "pmilc-telemetry", "pmilc-persist"}
FIFO = os.SCHED_FIFO

# 1. Validation: io_priority must be below the loop's priority.
bad = config(SIM_CONFIG, "bad.toml", f"enabled = false\npriority = {LOOP_PRIO}\nio_priority = {LOOP_PRIO}")
p = subprocess.run([PMILCD, "--config", bad, "--trials", "1", "--state-dir", os.path.join(WORK, "st-bad")],
                   capture_output=True, text=True, timeout=30)
lines = p.stderr.strip().splitlines()
check(p.returncode == 2 and len(lines) == 1 and "realtime.io_priority" in lines[0] and "below realtime.priority" in lines[0],
      f"io_priority = priority refused: exit 2, one line ({p.returncode}: {p.stderr.strip()[:200]})")

if not realtime_allowed():
    print("SKIP: SCHED_FIFO not permitted here (chrt -f 1 refused): the granted cases cannot run")
    sys.exit(1 if not check.ok else 77)

# 2. Sim backend, permitted: loop FIFO 80, every I/O thread FIFO 55.
cfg = config(SIM_CONFIG, "sim.toml", f'enabled = false\npriority = {LOOP_PRIO}\nio_priority = {IO_PRIO}\npolicy = "enforce"')
rc, out, err, th = run_sampled([PMILCD, "--config", cfg, "--realtime", "--trials", "2", "--lcm-url", URL, "--quiet",
                                "--state-dir", os.path.join(WORK, "st-sim")], IO_NAMES | {"pmilc-loop"})
print(f"sim: threads {th}")
check(rc == 0, f"sim --realtime: exit 0 ({rc}: {err.strip()[-200:]})")
check(th.get("pmilc-loop") == [(FIFO, LOOP_PRIO)], f"loop thread SCHED_FIFO {LOOP_PRIO} ({th.get('pmilc-loop')})")
for n in sorted(IO_NAMES):
    check(th.get(n) == [(FIFO, IO_PRIO)], f"{n} SCHED_FIFO {IO_PRIO} ({th.get(n)})")
check(f"realtime: I/O threads (LCM publish/receive, hw link, state saving): SCHED_FIFO priority {IO_PRIO}" in err,
      "stderr names the I/O threads' priority")

# 3. Not permitted (no CAP_SYS_NICE, RLIMIT_RTPRIO 0), policy "ignore": one clear line, SCHED_OTHER, runs on.
drop = ["prlimit", "--rtprio=0", "setpriv", "--inh-caps=-sys_nice", "--bounding-set=-sys_nice"]
if subprocess.run(drop + ["chrt", "-f", "1", "true"], capture_output=True).returncode == 0:
    check(False, "setpriv/prlimit could not take SCHED_FIFO away (the refused case cannot be shown)")
else:
    cfg = config(SIM_CONFIG, "ignore.toml", f'enabled = false\npriority = {LOOP_PRIO}\nio_priority = {IO_PRIO}\npolicy = "ignore"')
    rc, out, err, th = run_sampled(drop + [PMILCD, "--config", cfg, "--realtime", "--trials", "1", "--lcm-url", URL,
                                           "--quiet", "--state-dir", os.path.join(WORK, "st-ignore")], IO_NAMES)
    io_lines = [x for x in err.splitlines() if "I/O threads" in x]
    print(f"refused: threads {th}; {io_lines}")
    check(rc == 0, f"not permitted, policy ignore: exit 0 ({rc}: {err.strip()[-200:]})")
    check(len(io_lines) == 1 and f"SCHED_FIFO priority {IO_PRIO} refused" in io_lines[0] and "CAP_SYS_NICE" in io_lines[0]
          and "they run SCHED_OTHER" in io_lines[0], f"one line: I/O threads refused, why, what happens ({io_lines})")
    check(bool(th) and all(v[0] == os.SCHED_OTHER for vs in th.values() for v in vs), f"every thread SCHED_OTHER ({th})")

# 4. Hw backend over LCM against the emulator: the link's receive thread at io_priority too.
hw_cfg, sock = prepare(HW_CONFIG, os.path.join(WORK, "hw"), "lcm")
text = re.sub(r"^\[realtime\][^\[]*", f'[realtime]\nenabled = false\npriority = {LOOP_PRIO}\nio_priority = {IO_PRIO}\n\n',
              open(hw_cfg).read(), flags=re.M)
open(hw_cfg, "w").write(text)
emu = start_emulator(PY, "lcm", sock, URL)
rc, out, err, th = run_sampled([PMILCD, "--config", hw_cfg, "--backend", "hw", "--realtime", "--trials", "1", "--lcm-url",
                                URL, "--quiet", "--state-dir", os.path.join(WORK, "hw", "state")],
                               IO_NAMES | {"pmilc-loop", "pmilc-hw-rx"})
emu_out = stop_emulator(emu, "lcm")
print(f"hw: threads {th}")
check(rc == 0, f"hw --realtime: exit 0 ({rc}: {err.strip()[-300:]} {emu_out.strip()[-200:]})")
check(th.get("pmilc-hw-rx") == [(FIFO, IO_PRIO)], f"hw link receive thread SCHED_FIFO {IO_PRIO} ({th.get('pmilc-hw-rx')})")
check(th.get("pmilc-loop") == [(FIFO, LOOP_PRIO)], f"loop thread SCHED_FIFO {LOOP_PRIO} ({th.get('pmilc-loop')})")
# Memory is locked once, before the link opens (mlockall populates every mapping: ≈ 10 ms that, taken
# by the loop thread while the link streamed, tripped sensor-stale at trial 1 k 0–1), not by the loop.
lines = err.splitlines()
locked = [i for i, ln in enumerate(lines) if "realtime: memory locked (mlockall" in ln]
io_line = [i for i, ln in enumerate(lines) if "realtime: I/O threads" in ln]
check(len(locked) == 1 and io_line and locked[0] < io_line[0],
      f"hw: memory locked once, before the I/O threads and the link start ({locked}, {io_line})")
sys.exit(0 if check.ok else 1)
