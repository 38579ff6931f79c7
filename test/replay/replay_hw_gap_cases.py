"""pmilc-replay --verify of a hardware-backend log across link gaps (run inside a network namespace).

usage: replay_hw_gap_cases.py PYDIR LCMBIN PMILCD REPLAY SRCDIR PYSRC WORKDIR PYTHON HWDIR IODIR
pmilcd --backend hw against the rig emulator (test/integration/hw, case "learngaps": the node drops
its SENSOR frames for 30, 40 and 50 ms; finite-difference estimator), recorded by lcm-logger:
--verify is bit-exact over every tick, across the repeated samples and the ticks that spanned
several periods (the daemon counts skipped periods on hardware: LoopSetup::count_skipped_periods).
A recording that lost messages (the logger starved on this shared machine and the kernel counted the
dropped datagrams) is not a replay result: recorded again, up to 3 times (replay_util.record_complete).
"""
import os
import shutil
import sys

pydir, lcmbin, pmilcd, replay, srcdir, pysrc, work, python, hwdir, iodir = sys.argv[1:11]
sys.path[:0] = [pydir, pysrc, hwdir]
from hw_case_common import rt_prefix  # noqa: E402
from replay_util import Cases, patch_state, repeated_samples, rewrite, states, verify  # noqa: E402
from pmilc_lcm import pmilc_state_t  # noqa: E402

TRIALS, N = 5, 500          # daemon_hw_cases.py: 5 trials of T = 0.5 s at 1 kHz
GAP_TICKS = 30 + 40 + 50    # the emulator's three SENSOR drops [ms] = ticks
C = Cases(pydir, lcmbin, pysrc)
C.env["PYTHONPATH"] += os.pathsep + iodir
check = C.check

shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
log = os.path.join(work, "hw.lcmlog")
case = []


def hw_case():
    case[:] = [C.run(python, os.path.join(hwdir, "daemon_hw_cases.py"), "unix", "learngaps", pmilcd,
                     python, os.path.join(hwdir, "daemon-hw.toml"), os.path.join(work, "case"))]


C.record_complete(log, hw_case, lambda p: len(states(p, pmilc_state_t)) == TRIALS * N, "hw case → lcm-logger",
                  prefix=rt_prefix(50))
rc, out, err, res = verify(C, replay, work, log)
# The case's own claims (learning, sample ages) are pmilcd_hw_unix_learngaps's to judge; here only the log
# matters, so its exit code is information (the tick count and --verify below are the checks).
print(f"info: the hw learngaps case exited {case[0][0]}: {case[0][1].strip()[-200:]}")
ms = states(log, pmilc_state_t)
rep = repeated_samples(ms)
late = [(m.trial, m.k, m.sample_periods) for m in ms if m.sample_periods > 1]
print(f"info: {len(ms)} states, {len(rep)} repeated samples, {len(late)} ticks spanning > 1 period {late[:5]}")
check(len(rep) >= 0.8 * GAP_TICKS, f"the log holds the link gaps: {len(rep)} repeated samples (≥ {0.8 * GAP_TICKS:.0f})")
check(rc == 0 and res.get("status") == "identical" and res.get("ticks") == TRIALS * N,
      f"--verify bit-identical over all {TRIALS * N} ticks of the hw run (got rc {rc}, {res.get('status')}, "
      f"{res.get('ticks')} ticks)")
# A repeat only changes the estimate when logged as new if the held velocity is not 0 (FD: raw = 0
# vs hold): trial 1 of this case runs at u = 0 on a still muscle (x2 = 0 exactly), and a thread stall
# there can repeat a sample too (CI, 2026-12-14: trial 1 k 452), so the falsified tick is the first
# repeat with x̂2 ≠ 0 (the injected gaps fall in trials 2-5, where the muscle moves).
at = {(m.trial, m.k): m for m in ms}
moving = [tk for tk in rep if at[tk].x2 != 0.0]
check(bool(moving), f"a repeated sample while the muscle moves ({len(moving)} of {len(rep)})")
if moving and rc == 0:
    # That repeated sample logged as a new one (what update() assumed): found at that tick.
    t0, k0 = moving[0]
    seq = at[(t0, k0)].sample_sequence
    bad = os.path.join(work, "hw-seq.lcmlog")
    rewrite(log, bad, patch_state(pmilc_state_t, (t0, k0), sample_sequence=seq + 1))
    rc, out, err, res = verify(C, replay, work, bad)
    check(rc == 1 and (res.get("trial"), res.get("k")) == (t0, k0),
          f"a falsified sample_sequence at trial {t0} k {k0} differs there (got rc {rc}, {res.get('trial')}, {res.get('k')})")
sys.exit(1 if C.failures else 0)
