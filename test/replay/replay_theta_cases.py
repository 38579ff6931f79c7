"""θ̂ in the trial domain (issue 14) between real processes (run inside a network namespace):
pmilcd with [controller.theta] on (test/replay/replay-theta.toml: the sim plant's K 10 % above the model)
recorded by lcm-logger; θ̂ on PMILC_TRIAL and PMILC_BUFFERS; pmilc-replay --verify bit-exact across the
θ̂ swaps; each trial's fit with its 95 % intervals on PMILC_TRIAL and in the live table; the fit in flight
at the stop saved; what-if starting from the logged θ̂; the state file's θ̂ resumed by a second pmilcd; a
state file whose θ̂ lies outside the box refused.

usage: replay_theta_cases.py PYDIR LCMBIN PMILCD REPLAY SRCDIR PYSRC WORKDIR
"""
import os
import shutil
import struct
import sys

pydir, lcmbin, pmilcd, replay, srcdir, pysrc, work = sys.argv[1:8]
sys.path[:0] = [pydir, pysrc]
import lcm  # noqa: E402
from replay_util import URL, Cases, realtime_flags, states  # noqa: E402
from replay_util import verify as verify_log  # noqa: E402
from pmilc_lcm import pmilc_buffers_t, pmilc_state_t, pmilc_trial_t  # noqa: E402

TRIALS, N = 5, 1000                       # replay-theta.toml: T = 1 s at 1 kHz
K_TRUE = 1.1                              # [plant.model_error] spring_scale
C = Cases(pydir, lcmbin, pysrc)
check, run, record_complete = C.check, C.run, C.record_complete

shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
log = os.path.join(work, "theta.lcmlog")
cfg = os.path.join(srcdir, "replay-theta.toml")
state = os.path.join(work, "state")
drc = []


def daemon_run():
    shutil.rmtree(state, ignore_errors=True)
    drc[:] = [run(pmilcd, "--config", cfg, "--trials", str(TRIALS), "--lcm-url", URL, "--state-dir", state,
                  *realtime_flags())]  # not --quiet: the live table (θ̂ columns) is checked


FROM = 3  # the first trial with a θ̂ swap; --verify replays trials FROM..TRIALS (plant-state: no state before)


def complete(p):  # every tick of trials FROM..TRIALS reached the logger (a loaded host may lose earlier ones)
    return len([m for m in states(p, pmilc_state_t) if m.trial >= FROM]) == (TRIALS - FROM + 1) * N


record_complete(log, daemon_run, complete, "pmilcd (θ̂ on) → lcm-logger")
check(drc[0][0] == 0, f"pmilcd ran {TRIALS} trials with θ̂ on (exit {drc[0][0]}: {drc[0][2].strip()[:200]})")

# 1. θ̂ on the bus: every trial summary carries it, in the box, moving to the plant's K.
trials = states(log, pmilc_trial_t, "PMILC_TRIAL")
check(len(trials) == TRIALS and all(t.has_theta for t in trials), f"{TRIALS} PMILC_TRIAL messages with θ̂ (got {len(trials)})")
if len(trials) != TRIALS:
    sys.exit(1)
ks = [t.theta_spring_scale for t in trials]
print("θ̂ K after each trial:", ", ".join(f"{k:.4f}" for k in ks))
check(all(0.85 <= k <= 1.15 for k in ks), "θ̂ K stays in the [controller.theta] box [0.85, 1.15]")
check(abs(ks[-1] - K_TRUE) <= 0.02 * K_TRUE, f"θ̂ K within 2 % of the plant's {K_TRUE} after {TRIALS} trials (got {ks[-1]:.4f})")
check(trials[1].theta_applied_trial == 3, f"the rule: θ̂ of trial 1 runs from trial 3 (got {trials[1].theta_applied_trial})")
# What one trial identifies (the estimator's 95 % intervals): the fit of trial k completes on the worker during
# trial k + 1, so trial k + 1's summary carries it; index 0 K, 1 B, 2 lag [s]. The nominal-B, 10 ms plant and
# the K of 1.1: each identified, within the goal (K, B 2 %, lag 1 ms), its interval narrower than the goal.
for t in trials[1:]:
    lo, hi, v = t.theta_fit_lo, t.theta_fit_hi, t.theta_fit_value
    print(f"trial {t.trial}: fit of trial {t.theta_fit_trial}: K {v[0]:.4f} [{lo[0]:.4f}, {hi[0]:.4f}] "
          f"B {v[1]:.4f} [{lo[1]:.4f}, {hi[1]:.4f}] lag {v[2] * 1e3:.2f} [{lo[2] * 1e3:.2f}, {hi[2] * 1e3:.2f}] ms")
    check(t.theta_fit_trial == t.trial - 1 and all(t.theta_fit_identified),
          f"trial {t.trial}'s summary: the fit of trial {t.trial - 1}, every factor identified "
          f"(got trial {t.theta_fit_trial}, {list(t.theta_fit_identified)})")
    check(abs(v[0] - K_TRUE) <= 0.02 * K_TRUE and abs(v[1] - 1.0) <= 0.02 and abs(v[2] - 0.01) <= 1e-3,
          f"trial {t.trial}'s fit within the goal of the plant (K {K_TRUE}, B 1, lag 10 ms)")
    check(hi[0] - lo[0] < 0.02 * K_TRUE and hi[1] - lo[1] < 0.02 and hi[2] - lo[2] < 1e-3,
          f"trial {t.trial}'s intervals narrower than the goal's tolerance")
table = [ln for ln in drc[0][1].splitlines() if ln.strip()]
check(len(table) >= 1 and "theta K" in table[0] and "last fit" in table[0], f"the live table has θ̂ columns ({table[:1]})")
row = next((ln for ln in table if ln.split()[:1] == [str(TRIALS)]), "")
check(f"{ks[-1]:7.4f}" in row and f"t{TRIALS - 1} K [" in row, f"trial {TRIALS}'s row: θ̂ K and the last fit's intervals ({row})")
stop = next((ln for ln in drc[0][2].splitlines() if "applied at the stop" in ln), "")
check(f"θ̂ of trial {TRIALS}'s fit applied at the stop" in stop,
      f"the fit in flight at the stop (trial {TRIALS}) is waited for and saved ({stop or drc[0][2].strip()[-300:]})")

bufs = states(log, pmilc_buffers_t, "PMILC_BUFFERS")
check(len(bufs) >= TRIALS and all(b.has_theta for b in bufs), "every PMILC_BUFFERS carries the θ̂ its trial runs with")

# 2. --verify: bit-exact across the θ̂ swaps (replay rebuilds the law from the logged θ̂).
rc, out, err, res = verify_log(C, replay, work, log, "--from-trial", str(FROM))
print(out + err)
check(rc == 0 and res.get("status") == "identical", "--verify with θ̂ swaps: bit-identical")
n_ticks = (TRIALS - FROM + 1) * N
check(res.get("ticks") == n_ticks, f"--verify compared all {n_ticks} ticks of trials {FROM}-{TRIALS} (got {res.get('ticks')})")
check(res.get("theta_swaps", 0) >= 2, f"--verify rebuilt the law at the θ̂ swaps (got {res.get('theta_swaps')})")

# 3. What-if with θ̂ on: θ̂ starts from the θ̂ the logged trial ran with, not from the configured model.
rc, out, err = run(replay, log, "--config", cfg, "--from-trial", str(FROM))
note = next((ln for ln in out.splitlines() if "θ̂:" in ln), "")
b_from = next((b for b in bufs if b.trial == FROM), None)
want = f"starts from the logged θ̂ of trial {FROM} (K ×{b_from.theta_spring_scale:.6g}" if b_from else "(no BUFFERS)"
check(rc == 0 and want in note, f"what-if: {want} ({note or (out + err).strip()[-300:]})")

# 4. Resume: a second pmilcd continues from the θ̂ in the state file: the one the stop applied (the newest).
stop_k = stop.split("K ×")[1].split(",")[0] if "K ×" in stop else "?"
rc, out, err = run(pmilcd, "--config", cfg, "--trials", "1", "--state-dir", state, "--quiet")
print(err.strip())
line = next((ln for ln in err.splitlines() if "θ̂ K" in ln), "")
check(rc == 0 and "from the state file" in line, f"resumed θ̂ from the state file ({line})")
check(f"K ×{stop_k}," in line, f"resumed θ̂ K is the one applied at the stop ({stop_k})")

# 5. A state file whose θ̂ lies outside the configured box: refused like a corrupt file (exit 2, kept).
path = os.path.join(state, "learning.state")
b = bytearray(open(path, "rb").read())
check(struct.unpack_from("<I", b, 8)[0] == 2, "the state file is format version 2 (θ̂ section)")
struct.pack_into("<d", b, 80, 1.3)          # K factor outside [0.85, 1.15]
h = 0xcbf29ce484222325
for byte in bytes(b[:72]) + bytes(b[80:]):  # FNV-1a 64 over [0, 72) then the θ̂ section and the payload
    h = ((h ^ byte) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
struct.pack_into("<Q", b, 72, h)
open(path, "wb").write(bytes(b))
rc, out, err = run(pmilcd, "--config", cfg, "--trials", "1", "--state-dir", state, "--quiet")
check(rc == 2 and "[controller.theta] box" in err, f"θ̂ outside the box: exit 2 with a clear line (exit {rc}: {err.strip()[-200:]})")
check(open(path, "rb").read() == bytes(b), "the refused file is left untouched")

sys.exit(1 if C.failures else 0)
