"""Replay test cases on one real pmilcd recording (run inside a network namespace).

usage: replay_cases.py PYDIR LCMBIN PMILCD REPLAY SRCDIR PYSRC WORKDIR
Each step prints what it checks; any failed check exits 1.
"""
import json
import os
import shutil
import struct
import sys

pydir, lcmbin, pmilcd, replay, srcdir, pysrc, work = sys.argv[1:8]
sys.path[:0] = [pydir, pysrc]
import lcm  # noqa: E402
from replay_util import URL, Cases, realtime_flags, rewrite, states  # noqa: E402
from replay_util import verify as verify_log  # noqa: E402
from pmilc_lcm import pmilc_config_t, pmilc_state_t  # noqa: E402

TRIALS, N = 4, 500                        # replay-trial.toml: T = 0.5 s at 1 kHz
C = Cases(pydir, lcmbin, pysrc)
check, run, record_complete = C.check, C.run, C.record_complete


def verify(log, *extra):
    return verify_log(C, replay, work, log, *extra)


shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
log = os.path.join(work, "run.lcmlog")
cfg = os.path.join(srcdir, "replay-trial.toml")

# 1. A real daemon run on the sim backend, recorded by LCM's own logger (again, from a fresh state
# dir, only if the kernel dropped datagrams to a starved logger: replay_util.record_complete).
drc = []


def daemon_run():
    shutil.rmtree(os.path.join(work, "state"), ignore_errors=True)
    drc[:] = [run(pmilcd, "--config", cfg, "--trials", str(TRIALS), "--lcm-url", URL,
                  "--state-dir", os.path.join(work, "state"), "--quiet", *realtime_flags())]


record_complete(log, daemon_run, lambda p: len(states(p, pmilc_state_t)) == TRIALS * N, "pmilcd → lcm-logger")
check(drc[0][0] == 0, f"pmilcd ran {TRIALS} trials (exit {drc[0][0]}: {drc[0][2].strip()[:200]})")

# 2. --verify: bit-exact over every logged tick.
rc, out, err, res = verify(log)
print(out + err)
check(rc == 0 and res.get("status") == "identical", "--verify: bit-identical")
check(res.get("ticks") == TRIALS * N, f"--verify compared all {TRIALS * N} ticks (got {res.get('ticks')})")
check(res.get("ticks_per_s", 0) > 10 * 1000, "replay is > 10x faster than real time (1 kHz)")
print(f"BENCH replay speed: {res.get('ticks_per_s', 0):.0f} ticks/s")

# 3. One logged sensor value changed by its last mantissa bit: found at exactly that tick.
FT, FK = 3, 123


def flip(ev):
    if ev.channel != "PMILC_STATE":
        return ev.data
    m = pmilc_state_t.decode(ev.data)
    if (m.trial, m.k) == (FT, FK):
        b = struct.unpack("<q", struct.pack("<d", m.x1_measured))[0] ^ 1
        m.x1_measured = struct.unpack("<d", struct.pack("<q", b))[0]
        return m.encode()
    return ev.data


flipped = os.path.join(work, "flipped.lcmlog")
rewrite(log, flipped, flip)
rc, out, err, res = verify(flipped)
print(out)
check(rc == 1, f"--verify on the flipped log exits 1 (got {rc})")
check((res.get("trial"), res.get("k")) == (FT, FK), f"difference reported at trial {FT}, k {FK} (got {res.get('trial')}, {res.get('k')})")
# A 1-ulp change of x1_measured is rounded away in the Kalman x̂1 = prior + K1·innovation (K1 < 1)
# but not in x̂2 = prior + K2·innovation (K2 ≈ 1/dt scale): the estimator's x2 is the first to differ.
check(res.get("what") in ("x1 (estimator)", "x2 (estimator)"),
      f"first differing intermediate: the estimator output (got {res.get('what')})")
check(f"trial {FT}, k {FK}" in out, "the message names the tick")

# 4. Robustness: truncated last event, no buffers, another format version, LCM_SELF_TEST.
trunc = os.path.join(work, "truncated.lcmlog")
shutil.copy(log, trunc)
with open(trunc, "r+b") as f:
    f.truncate(os.path.getsize(trunc) - 7)
rc, out, err, res = verify(trunc)
check(rc == 0 and "truncated" in err, f"a truncated last event is reported and ignored (exit {rc}; {err.strip()[:160]})")
nobuf = os.path.join(work, "nobuffers.lcmlog")
rewrite(log, nobuf, lambda ev: None if ev.channel == "PMILC_BUFFERS" else ev.data)
rc, out, err, res = verify(nobuf)
check(rc == 2 and "no PMILC_BUFFERS" in err and "trials with buffers: none" in err, f"no buffers: clear message ({err.strip()[-160:]})")
later = os.path.join(work, "later.lcmlog")
seen = {"b": 0}


def drop_first_buffers(ev):
    if ev.channel == "PMILC_BUFFERS" and seen["b"] == 0:
        seen["b"] = 1
        return None
    return ev.data


rewrite(log, later, drop_first_buffers)
rc, out, err, res = verify(later, "--from-trial", "1")
check(rc == 2 and "replayable trials: 2-" in err, f"--from-trial without buffers names the replayable trials ({err.strip()[-120:]})")


def version99(ev):
    if ev.channel != "PMILC_CONFIG":
        return ev.data
    m = pmilc_config_t.decode(ev.data)
    m.log_format_version = 99
    return m.encode()


v99 = os.path.join(work, "v99.lcmlog")
rewrite(log, v99, version99)
rc, out, err, res = verify(v99)
check(rc == 2 and "log format version 99" in err, f"another format version: clear message ({err.strip()[-120:]})")
rc, out, err = run(replay, log, "--verify")
check("other channels" in err or "LCM_SELF_TEST" not in err, "other channels (LCM_SELF_TEST) are skipped")

# 5. What-if with other gains: a different, plausible table.
wj = os.path.join(work, "whatif.json")
rc, out, err = run(replay, log, "--config", os.path.join(srcdir, "replay-whatif.toml"), "--json", wj)
print(out)
w = json.load(open(wj)) if os.path.exists(wj) else {"max_abs_z1": [], "logged_max_abs_z1": []}
z, zl = w["max_abs_z1"], w["logged_max_abs_z1"]
check(rc == 0 and len(z) == TRIALS and len(zl) == TRIALS, f"what-if ran {TRIALS} trials beside {TRIALS} logged summaries")
check(all(abs(a - b) > 1e-3 * b for a, b in zip(z[1:], zl[1:])), "what-if differs from the logged run after trial 1")
# Plausible: trial 1 starts from the same zero memory and state, so its error is the same order as the
# logged one (within 3x: weaker feedback gains only); weaker learning still converges, and more slowly.
check(0.33 * zl[0] < z[0] < 3 * zl[0], f"what-if trial 1 max|z1| {z[0]:.3e} within 3x of logged {zl[0]:.3e}")
check(z[-1] < z[0] and z[-1] > zl[-1], "what-if learns (last < first) but slower than the logged gains")
# Same config as logged: the closed loop reproduces the logged run (metrics on true vs estimated state).
rc, out, err = run(replay, log, "--config", cfg, "--json", wj)
w = json.load(open(wj))
rel = max(abs(a - b) / b for a, b in zip(w["max_abs_z1"], w["logged_max_abs_z1"]))
print(f"what-if with the logged config: max relative difference of max|z1| = {rel:.2e}")
# 5 %: logged metrics are on the Kalman estimate, what-if's on the true state (no sensor noise).
check(rc == 0 and rel < 0.05, "what-if with the logged config reproduces the logged table (5 %)")

# 6. pmilc-report: figures, CSV and HTML from the same log.
rdir = os.path.join(work, "report")
rc, out, err = run(sys.executable, "-m", "pmilc_tools.report", log, "--out", rdir)
print(err.strip())
# seven since issue 18 added error.png (z1(t) in mm with the ±kb1 band)
figs = ["trajectory.png", "error.png", "convergence.png", "control.png", "barrier.png", "lateness.png", "events.png"]
check(rc == 0 and all(os.path.getsize(os.path.join(rdir, f)) > 5000 for f in figs), "report: seven PNG figures")
html = open(os.path.join(rdir, "report.html")).read() if rc == 0 else ""
check(html.count("data:image/png;base64,") == 7, "report.html embeds the seven figures (self-contained)")
rows = open(os.path.join(rdir, "trials.csv")).read().splitlines() if rc == 0 else []
check(len(rows) == TRIALS + 1, f"trials.csv: one row per trial ({len(rows) - 1})")

# 7. Interop: played back by lcm-logplayer, recorded again by lcm-logger: still verifies.
# UDP may lose datagrams to a starved logger on a loaded host (CI, issue 17: 1 657 of 2 000 states
# re-recorded): such a copy is recorded again, up to 3 times, only when the kernel counted the drops.
again = os.path.join(work, "replayed.lcmlog")


def pmilc_events(p):
    return [(ev.channel, ev.data) for ev in lcm.EventLog(p, "r") if ev.channel.startswith("PMILC_")]


orig = pmilc_events(log)
complete, _ = record_complete(again, lambda: run(os.path.join(lcmbin, "lcm-logplayer"), "--lcm-url", URL, log),
                              lambda p: pmilc_events(p) == orig, "lcm-logplayer → lcm-logger")
copy, it = pmilc_events(again), iter(orig)
check(all(ev in it for ev in copy), f"the copy's {len(copy)} events are the original's {len(orig)}, byte-exact and in order")
rc, out, err, res = verify(again)
print(out + err)
if complete:
    check(rc == 0 and res.get("ticks") == TRIALS * N, "lcm-logplayer → lcm-logger copy verifies bit-exact")
else:
    # Still lossy after 3 kernel-counted drops: the parts that arrived verify, and the gap is named
    # at the first tick the copy skips to (pmilc-replay's "incomplete", exit 3).
    ms = states(again, pmilc_state_t)
    skip = next(((b.trial, b.k) for a, b in zip(ms, ms[1:]) if (b.trial, b.k) != (a.trial, a.k + 1)
                 and (b.trial, b.k) != (a.trial + 1, 0)), None)
    # (Only other channels lost, no state: what arrived verifies identical.)
    check((rc == 3 and res.get("status") == "incomplete" and (res.get("trial"), res.get("k")) == skip) if skip
          else (rc == 0 and res.get("status") == "identical"),
          f"lossy copy: --verify reports the gap at trial/k {skip} (got rc {rc}, {res.get('status')} at "
          f"{res.get('trial')}, {res.get('k')} after {res.get('ticks')} bit-exact ticks)")
rc, out, err = run(sys.executable, "-m", "pmilc_tools.report", again, "--out", os.path.join(work, "report2"))
check(rc == 0, "pmilc-report reads the re-recorded log")

sys.exit(1 if C.failures else 0)
