"""θ̂ in the trial domain (issue 14) between real processes (run inside a network namespace):
pmilcd with [controller.theta] on (test/replay/replay-theta.toml: the sim plant's K 10 % above the model)
recorded by lcm-logger; θ̂ on PMILC_TRIAL and PMILC_BUFFERS; pmilc-replay --verify bit-exact across the
θ̂ swaps; the state file's θ̂ resumed by a second pmilcd; a state file whose θ̂ lies outside the box refused.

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
    drc[:] = [run(pmilcd, "--config", cfg, "--trials", str(TRIALS), "--lcm-url", URL, "--state-dir", state, "--quiet",
                  *realtime_flags())]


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
bufs = states(log, pmilc_buffers_t, "PMILC_BUFFERS")
check(len(bufs) >= TRIALS and all(b.has_theta for b in bufs), "every PMILC_BUFFERS carries the θ̂ its trial runs with")

# 2. --verify: bit-exact across the θ̂ swaps (replay rebuilds the law from the logged θ̂).
rc, out, err, res = verify_log(C, replay, work, log, "--from-trial", str(FROM))
print(out + err)
check(rc == 0 and res.get("status") == "identical", "--verify with θ̂ swaps: bit-identical")
n_ticks = (TRIALS - FROM + 1) * N
check(res.get("ticks") == n_ticks, f"--verify compared all {n_ticks} ticks of trials {FROM}-{TRIALS} (got {res.get('ticks')})")
check(res.get("theta_swaps", 0) >= 2, f"--verify rebuilt the law at the θ̂ swaps (got {res.get('theta_swaps')})")

# 3. Resume: a second pmilcd continues from the θ̂ in the state file.
rc, out, err = run(pmilcd, "--config", cfg, "--trials", "1", "--state-dir", state, "--quiet")
print(err.strip())
line = next((ln for ln in err.splitlines() if "θ̂ K" in ln), "")
check(rc == 0 and "from the state file" in line, f"resumed θ̂ from the state file ({line})")
check(f"K ×{ks[-1]:.6g}" in line, f"resumed θ̂ K is the last published one ({ks[-1]:.6g})")

# 4. A state file whose θ̂ lies outside the configured box: refused like a corrupt file (exit 2, kept).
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
