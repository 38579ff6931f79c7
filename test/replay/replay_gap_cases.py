"""pmilc-replay --verify across sensor-sample gaps (run inside a network namespace).

usage: replay_gap_cases.py PYDIR LCMBIN PMILCD REPLAY SRCDIR PYSRC WORKDIR
A sim run with a 30 ms sensor-dropout (the sample repeated, its sequence held: what a link gap
looks like to the estimator) under the finite-difference and the Kalman estimator, recorded by
lcm-logger: --verify is bit-exact only if it replays update_sample() with the logged
sample_sequence and sample_periods; a falsified sequence or period count is found at its tick.
A log of the previous pmilc_state_t (before those fields) gives one clear line.
Each step prints what it checks; any failed check exits 1.
"""
import os
import shutil
import sys

pydir, lcmbin, pmilcd, replay, srcdir, pysrc, work = sys.argv[1:8]
sys.path[:0] = [pydir, pysrc]
from replay_util import URL, Cases, patch_state, realtime_flags, repeated_samples, rewrite, states  # noqa: E402
from replay_util import verify as verify_log  # noqa: E402
from pmilc_lcm import pmilc_state_t  # noqa: E402

TRIALS, N = 3, 500                        # replay-trial.toml: T = 0.5 s at 1 kHz
FAULT_TRIAL, FAULT_START_S, FAULT_S = 2, 0.2, 0.03  # inside stale_after_s = 0.2: bridged, no trip
# pmilc_state_t before sample_sequence/sample_periods (commit b6c561f): its LCM fingerprint and the
# encoded size; the new type appends int64 + int32 (12 bytes) to the same layout.
OLD_FINGERPRINT, OLD_SIZE = bytes.fromhex("ad4dcfd85b6590e3"), 175
ESTIMATOR_OUT = ("x1 (estimator)", "x2 (estimator)")  # --verify's first fields, the estimator's output
C = Cases(pydir, lcmbin, pysrc)
check, run, record_complete = C.check, C.run, C.record_complete


def verify(log):
    return verify_log(C, replay, work, log)



shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
base = open(os.path.join(srcdir, "replay-trial.toml")).read()
KALMAN = 'kind = "kalman"'
assert KALMAN in base, "replay-trial.toml: the estimator line moved"
fault = (f'\n[[faults]]\nkind = "sensor-dropout"\ntrial = {FAULT_TRIAL}\nstart_s = {FAULT_START_S}\n'
         f'duration_s = {FAULT_S}\nmagnitude = 0.0\n')
fd_log = None
for est in ("finite-difference", "kalman"):
    cfg = os.path.join(work, f"{est}.toml")
    with open(cfg, "w") as f:
        f.write(base.replace(KALMAN, f'kind = "{est}"') + fault)
    log = os.path.join(work, f"{est}.lcmlog")
    drc = []

    def daemon_run():  # a fresh state dir each attempt (record_complete records again only on kernel-counted loss)
        shutil.rmtree(os.path.join(work, f"state-{est}"), ignore_errors=True)
        drc[:] = [run(pmilcd, "--config", cfg, "--trials", str(TRIALS), "--lcm-url", URL,
                      "--state-dir", os.path.join(work, f"state-{est}"), "--quiet", *realtime_flags())]

    record_complete(log, daemon_run, lambda p: len(states(p, pmilc_state_t)) == TRIALS * N, f"{est}: pmilcd → lcm-logger")
    check(drc[0][0] == 0, f"{est}: pmilcd ran {TRIALS} trials (exit {drc[0][0]}: {drc[0][2].strip()[:200]})")
    ms = states(log, pmilc_state_t)
    # The gap is in the log: ticks whose sample repeats the previous tick's (same sequence).
    rep = repeated_samples(ms)
    check(len(rep) >= 0.8 * FAULT_S * 1000 and all(t == FAULT_TRIAL for t, _ in rep),
          f"{est}: the log holds the gap: {len(rep)} repeated samples, all in trial {FAULT_TRIAL} "
          f"(k {rep[0][1] if rep else '-'}..{rep[-1][1] if rep else '-'})")
    check(all(m.sample_periods == 1 for m in ms), f"{est}: sim backend: sample_periods = 1 on every tick")
    check(not any(m.supervisor_state for m in ms), f"{est}: the {FAULT_S * 1000:.0f} ms gap was bridged (no trip)")

    rc, out, err, res = verify(log)
    print(out + err)
    check(rc == 0 and res.get("status") == "identical" and res.get("ticks") == TRIALS * N,
          f"{est}: --verify bit-identical over all {TRIALS * N} ticks across the gap (got {res.get('status')}, "
          f"{res.get('ticks')} ticks)")
    if not rep:
        continue
    # Falsified: the first repeated sample logged as a new one (what update() assumed): found there.
    (t0, k0), (t1, k1) = rep[0], rep[-1]
    first = next(m for m in ms if (m.trial, m.k) == (t0, k0))
    bad = os.path.join(work, f"{est}-seq.lcmlog")
    rewrite(log, bad, patch_state(pmilc_state_t, (t0, k0), sample_sequence=first.sample_sequence + 1))
    rc, out, err, res = verify(bad)
    print(out.strip())
    check(rc == 1 and (res.get("trial"), res.get("k")) == (t0, k0) and res.get("what") in ESTIMATOR_OUT,
          f"{est}: a falsified sample_sequence at trial {t0} k {k0} differs there, in the estimate (got rc {rc}, "
          f"{res.get('trial')}, {res.get('k')}, {res.get('what')})")
    # Falsified: a repeated tick logged as spanning 2 periods: the next new sample's interval is one
    # tick longer (FD: Δx/(n dt) and α_n; Kalman: one more prediction, under the repeat already).
    bad = os.path.join(work, f"{est}-periods.lcmlog")
    rewrite(log, bad, patch_state(pmilc_state_t, (t1, k1), sample_periods=2))
    rc, out, err, res = verify(bad)
    print(out.strip())
    want_k = k1 + 1 if est == "finite-difference" else k1
    check(rc == 1 and (res.get("trial"), res.get("k")) == (t1, want_k),
          f"{est}: sample_periods = 2 at trial {t1} k {k1} differs at k {want_k} (got rc {rc}, {res.get('trial')}, "
          f"{res.get('k')}, {res.get('what')})")
    rewrite(log, bad, patch_state(pmilc_state_t, (t1, k1), sample_periods=0))
    rc, out, err, res = verify(bad)
    check(rc == 3 and res.get("k") == k1 and "sample_periods = 0" in out,
          f"{est}: sample_periods = 0 (corrupt) stops there with a message (rc {rc}: {out.strip()[-120:]})")
    if est == "finite-difference":
        fd_log = log

# A log of the previous pmilc_state_t (an older pmilcd): its STATE messages re-encoded in the old
# layout (the two new fields cut, the old fingerprint): one clear line, exit 2, from both tools.
if fd_log:
    old = os.path.join(work, "old-version.lcmlog")
    rewrite(fd_log, old, lambda ev: OLD_FINGERPRINT + ev.data[8:OLD_SIZE] if ev.channel == "PMILC_STATE" else ev.data)
    rc, out, err, res = verify(old)
    print(err.strip())
    check(rc == 2 and len(err.strip().splitlines()) == 1 and "another pmilc_state_t version" in err
          and OLD_FINGERPRINT.hex() in err and "older" in err,
          f"pmilc-replay --verify on an old-version log: exit 2, one line naming the fingerprints (rc {rc})")
    rc, out, err = run(replay, old, "--config", os.path.join(work, "finite-difference.toml"))
    check(rc == 2 and "another pmilc_state_t version" in err, f"pmilc-replay --config (what-if) on it: the same line (rc {rc})")
    rc, out, err = run(sys.executable, "-m", "pmilc_tools.report", old, "--out", os.path.join(work, "report-old"))
    print(err.strip())
    check(rc != 0 and "another pmilc_state_t version" in err and "Traceback" not in err,
          f"pmilc-report on it: one clear line, no traceback (rc {rc})")

sys.exit(1 if C.failures else 0)
