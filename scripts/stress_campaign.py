"""pmilcd --realtime under stress (issue 17 item 3), run by scripts/stress-campaign.sh inside a private
network namespace. For each backend (sim; hw = pmilc-rig --realtime on the unix CAN link) and each
stressor (cpu: stress-ng hogs on every core; mem: memory pressure; disk: heavy writes on the state
dir's file system; lcm-flood: garbage datagrams on the daemon's multicast group) the daemon runs
STRESS seconds under it, then CALM seconds with it stopped. Judged from the daemon's own output
(its per-trial table, trip lines and stop summary; nothing depends on lossless UDP):
  - no lost or repeated trial (the table's trial numbers are consecutive, each once);
  - the state file holds the last trial, no save failed, no snapshot skipped (saved at every boundary);
  - every trip is explained by the run's own lateness record: its line names a stall (a tick that
    woke > 1 period late or spanned several) or, for sensor-stale, a sample older than stale_after_s;
  - figures: trips under stress and after it, p99/max wake-up lateness, overruns.
usage: stress_campaign.py BUILD STRESS_S CALM_S BACKENDS STRESSORS WORK   (or --self-test)
"""
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URL = "udpm://239.255.76.67:7667?ttl=0"  # only inside the namespace
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)\s*(.*)$")
TRIP = re.compile(r"supervisor trip: (\S+) at trial (\d+) k (\d+) .*?\); (.*)$")
AGE = re.compile(r"sample age at the trip ([0-9.]+) ms")
STOP = re.compile(r"stopped after (\d+) trials \(last (\d+)\).*overruns (\d+), lateness p50 (\S+) us p99 (\S+) us "
                  r"max (\S+) us, trips (\d+).*state .* \(trial (-?\d+)\)")
STRESSORS = {  # stress-ng arguments; lcm-flood is this script's own flooder
    "cpu": lambda work: ["--cpu", str(os.cpu_count())],
    "mem": lambda work: ["--vm", "2", "--vm-bytes", "1G", "--vm-keep"],
    "disk": lambda work: ["--hdd", "2", "--hdd-bytes", "512M", "--temp-path", work],
    "lcm-flood": None,
}


def explained(reason, note, stale_after_ms):
    """A trip is explained when its line names a stall, or (sensor-stale) a sample at least stale_after old."""
    if note.startswith("stall:"):
        return True
    m = AGE.search(note)
    return reason == "sensor-stale" and m is not None and float(m.group(1)) >= stale_after_ms


SKIPPED = re.compile(r"(\d+) trial snapshots not saved")


def judge(out, err, stale_after_ms, stress_end_trial, strict_saves=True):
    """-> (failures, figures) from pmilcd's stdout/stderr. strict_saves False (the CI smoke): a skipped
    snapshot (the previous save still in its fsync when the next trial ended: the host's disk latency) is
    a figure, not a failure; it is counted and reported by pmilcd either way, never silent."""
    fails, rows = [], [int(m.group(1)) for m in map(ROW.match, out.splitlines()) if m]
    if rows != list(range(rows[0], rows[0] + len(rows))) if rows else True:
        fails.append(f"trials not consecutive / repeated / none: {rows[:5]}…{rows[-5:]}")
    trips = [TRIP.search(x).groups() for x in err.splitlines() if TRIP.search(x)]
    for reason, trial, k, note in trips:
        if not explained(reason, note, stale_after_ms):
            fails.append(f"unexplained trip {reason} at trial {trial} k {k}: {note}")
    st = STOP.search(out)
    if not st:
        fails.append("no stop summary on stdout")
        return fails, {}
    n, last, overruns, p50, p99, mx, ntrips, saved = st.groups()
    if int(saved) != int(last):
        fails.append(f"state file holds trial {saved}, the last trial was {last}")
    if "state saves failed" in err:
        fails.append("a state save failed: " + next(x for x in err.splitlines() if "saves failed" in x))
    skipped = sum(int(m.group(1)) for m in map(SKIPPED.search, err.splitlines()) if m)
    if skipped and strict_saves:
        fails.append(f"{skipped} trial snapshots skipped (not saved at their boundary)")
    if int(ntrips) != len(trips):
        fails.append(f"summary says {ntrips} trips, {len(trips)} trip lines")
    calm = [t for t in trips if int(t[1]) > stress_end_trial]
    return fails, {"trials": int(n), "trips": len(trips), "snapshots_skipped": skipped, "trips_after_stress": len(calm), "overruns": int(overruns),
                   "p50_us": float(p50), "p99_us": float(p99), "max_us": float(mx),
                   "trip_lines": [f"{r} trial {t} k {k}: {note}" for r, t, k, note in trips]}


def flood(stop):
    """Garbage on the daemon's group and port: random bytes, truncated and foreign LCM packets."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    junk = [os.urandom(n) for n in (8, 64, 300, 1400)]
    lcm_like = [b"LC02" + os.urandom(4) + b"PMILC_COMMAND\0" + os.urandom(40), b"LC02" + os.urandom(4) + b"PMILC_STATE\0"]
    i = 0
    while not stop.is_set():
        s.sendto((junk + lcm_like)[i % 6], ("239.255.76.67", 7667))
        i += 1
    return i


def case(build, backend, stressor, stress_s, calm_s, work):
    w = os.path.join(work, f"{backend}-{stressor}")
    subprocess.run(["rm", "-rf", w])
    os.makedirs(w)
    if backend == "sim":
        cfg_src, trial_s = os.path.join(ROOT, "test/integration/short-trial.toml"), 0.5
    else:
        cfg_src, trial_s = os.path.join(ROOT, "configs/rig-hw.toml"), 2.0
    text = open(cfg_src).read()
    sock = os.path.join(w, "rig.sock")
    text = re.sub(r"^link = .*$", f'link = "unix:{sock}"', text, flags=re.M)
    cfg = os.path.join(w, "daemon.toml")
    open(cfg, "w").write(text)
    stale_after_ms = float(re.search(r"^stale_after_s = ([0-9.e-]+)", text, re.M).group(1)) * 1e3
    rig = None
    if backend == "hw":
        rig = subprocess.Popen([os.path.join(ROOT, ".venv/bin/pmilc-rig"), "--can", f"pmilc_unix:{sock}",
                                "--exit-when-host-leaves", "--realtime", "--gap-stats", os.path.join(w, "gaps.json")],
                               stdout=subprocess.DEVNULL, stderr=open(os.path.join(w, "rig.log"), "w"))
        for _ in range(50):
            if os.path.exists(sock):
                break
            time.sleep(0.1)
    d = subprocess.Popen([os.path.join(build, "bin/pmilcd"), "--config", cfg, "--backend", backend, "--realtime",
                          "--trials", "0", "--lcm-url", URL, "--state-dir", os.path.join(w, "state")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)  # start-up (hw: the node's first sample) before the stress
    stop, sp, fl = threading.Event(), None, None
    if STRESSORS[stressor]:
        sp = subprocess.Popen(["stress-ng"] + STRESSORS[stressor](w) + ["--timeout", f"{stress_s:.0f}s", "--quiet"])
    else:
        fl = threading.Thread(target=flood, args=(stop,), daemon=True)
        fl.start()
    t_stress = time.monotonic()
    time.sleep(stress_s)
    stop.set()
    if sp:
        sp.send_signal(signal.SIGTERM)
        sp.wait(timeout=30)
    # Trials that began after the stress ended are the calm phase (1 s of start-up before it).
    stress_end_trial = int((time.monotonic() - t_stress + 1.0) / trial_s) + 1
    time.sleep(calm_s)
    d.send_signal(signal.SIGINT)
    out, err = d.communicate(timeout=60)
    if rig:
        try:
            rig.wait(timeout=10)
        except subprocess.TimeoutExpired:
            rig.kill()
    open(os.path.join(w, "pmilcd.out"), "w").write(out)
    open(os.path.join(w, "pmilcd.err"), "w").write(err)
    fails, fig = judge(out, err, stale_after_ms, stress_end_trial, os.environ.get("STRICT_SAVES", "1") == "1")
    gaps = open(os.path.join(w, "rig.log")).read().strip().splitlines()[-1:] if rig else []
    return fails, fig, gaps


def self_test():
    """The checks on canned output: each must catch what it is for."""
    stop = ("pmilcd: stopped after 3 trials (last 3), 1500 ticks, overruns 2, lateness p50 10.0 us p99 90.0 us "
            "max 900.0 us, trips 1, telemetry drops 0, state st/learning.state (trial 3)\n")
    rows = "".join(f"{t:7d} 1.0e-03 1.0e-02 0 0 12.0 \n" for t in (1, 2, 3))
    late = "pmilcd: supervisor trip: sensor-stale at trial 2 k 9 (valve at safe pressure, learning held); "
    good = late + "stall: the loop woke 7.000 ms late at trial 2 k 8 (max …), up to 7 periods per tick, sample age at the trip 7.000 ms\n"
    bad = late + "no stall: max wake-up lateness 0.050 ms over the 9 ticks up to the trip (period 1.000 ms), sample age at the trip 0.300 ms\n"
    ok = []
    f, fig = judge(rows + stop, good, 5.0, 3)
    ok.append(("explained trip passes", f == [] and fig["trips"] == 1))
    ok.append(("unexplained trip fails", any("unexplained" in x for x in judge(rows + stop, bad, 5.0, 3)[0])))
    ok.append(("lost trial fails", any("consecutive" in x for x in judge(rows.replace("      2 ", "      4 "), good, 5.0, 3)[0])))
    ok.append(("repeated trial fails", any("consecutive" in x for x in judge(rows + rows, good, 5.0, 3)[0])))
    ok.append(("unsaved last trial fails", any("state file" in x for x in judge(rows + stop.replace("(trial 3)", "(trial 2)"), good, 5.0, 3)[0])))
    skip = good + "pmilcd: 1 trial snapshots not saved (…)\n"
    ok.append(("skipped snapshot fails", any("snapshot" in x for x in judge(rows + stop, skip, 5.0, 3)[0])))
    ok.append(("skipped snapshot counted when not strict", judge(rows + stop, skip, 5.0, 3, False) == ([], judge(rows + stop, skip, 5.0, 3, False)[1])
               and judge(rows + stop, skip, 5.0, 3, False)[1]["snapshots_skipped"] == 1))
    ok.append(("failed save fails", any("save failed" in x for x in judge(rows + stop, good + "pmilcd: 2 state saves failed\n", 5.0, 3, False)[0])))
    for what, passed in ok:
        print(("ok   " if passed else "FAIL ") + "self-test: " + what)
    return all(p for _, p in ok)


def main():
    if sys.argv[1:] == ["--self-test"]:
        return 0 if self_test() else 1
    if not self_test():  # the checks themselves first: a campaign whose checks cannot fail proves nothing
        return 1
    build, stress_s, calm_s, backends, stressors, work = sys.argv[1:7]
    stress_s, calm_s = float(stress_s), float(calm_s)
    bad = 0
    print(f"stress-campaign: {stress_s:.0f} s of stress + {calm_s:.0f} s calm per case; backends {backends}; "
          f"stressors {stressors}; {os.cpu_count()} CPUs, load {open('/proc/loadavg').read().split()[:3]}", flush=True)
    for backend in backends.split(","):
        for stressor in stressors.split(","):
            fails, fig, gaps = case(build, backend, stressor, stress_s, calm_s, work)
            bad += bool(fails)
            print(f"{backend:3s} {stressor:9s}: {'ok  ' if not fails else 'FAIL'} {fig.get('trials', 0)} trials, trips "
                  f"{fig.get('trips', '-')} ({fig.get('trips_after_stress', '-')} after the stress), overruns "
                  f"{fig.get('overruns', '-')}, snapshots skipped {fig.get('snapshots_skipped', '-')}, lateness p50 {fig.get('p50_us', '-')} p99 {fig.get('p99_us', '-')} max "
                  f"{fig.get('max_us', '-')} µs; load {open('/proc/loadavg').read().split()[0]}", flush=True)
            for line in fig.get("trip_lines", [])[:5] + gaps + fails:
                print("      " + line, flush=True)
    print(f"stress-campaign: {bad} case(s) failed a check")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
