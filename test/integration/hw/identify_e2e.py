"""pmilcd --identify against pmilc-rig over the unix CAN link, recorded by lcm-logger, then pmilc-identify on
the log (issue 15): the emulator's muscle is not the paper's — F ×1.06, K ×0.90, B ×1.20, valve lag 15 ms, 62 N
load — and the [model] pmilc-identify writes must be that muscle.

usage: identify_e2e.py PMILCD PMILC_IDENTIFY PYTHON CONFIG WORK [full]   (inside a network namespace)
CONFIG is configs/rig-hw.toml; the script sets the unix link, the emulator's load, the loaded-machine supervisor
timing of the other hw tests (stale 0.2 s; 1000 overruns in a row: the shared machine stalls), a private state dir, and (unless "full") a 45 s experiment (ramps twice as fast, shorter segments).
Checks (tolerances: the short experiment's, measured with margin; the full 88 s one is docs/results-identify.md):
  - pmilcd exits 0, "experiment complete", 0 trips, |x1| < ks1 and |x2| < ks2 in every STATE of the log;
  - no state file is written (the learned buffers untouched);
  - pmilc-identify exits 0 and its [model] reads back through the config reader (pmilcd accepts it);
  - F, K (both branches), B (both branches) within 3 % of the emulator's over 1.3–5.5 bar (low K: 1.3–1.7 bar),
    the lag within 2 ms (the link adds up to a tick of delay the fit reads as lag).
"""
import os
import re
import subprocess
import sys
import time
import tomllib

from hw_case_common import Checks, prepare

PMILCD, IDENT, PY, CONFIG, WORK = sys.argv[1:6]
FULL = len(sys.argv) > 6 and sys.argv[6] == "full"
F_S, K_S, B_S, LAG_MS, LOAD_N = 1.06, 0.90, 1.20, 15.0, 62.0
URL = "udpm://239.255.76.67:7667?ttl=0"  # only ever inside the test's network namespace
check = Checks()

edits = [(r"^load_weight_N = .*$", f"load_weight_N = {LOAD_N}"),
         (r"^stale_after_s = .*$", "stale_after_s = 0.2"),
         (r"^overrun_run_limit = .*$", "overrun_run_limit = 1000"),
         (r"^max_sample_age_s = .*$", "max_sample_age_s = 0.1"),
         # the Python node can be descheduled between a setpoint and its sample (daemon-hw.toml: 0.2 s; 0.2 tripped
         # setpoint-not-applied 3.8 s into this run on the loaded machine)
         (r"^heartbeat_timeout_s = (.*)$", r"heartbeat_timeout_s = \1\nnode_response_s = 1.0"),
         (r'^dir = "build/state".*$', f'dir = "{WORK}/state"')]
cfg, sock = prepare(CONFIG, WORK, "unix", edits)
if not FULL:
    with open(cfg, "a") as f:
        f.write("\n[identify]\nmax_total_s = 45.0\nsegment_s = 5.0\nlow_ramps = 2\nramp_rate_Pa_per_s = 1e5\nlow_ramp_rate_Pa_per_s = 2e4\n")

log = os.path.join(WORK, "identify.lcmlog")
# The logger binary itself (the venv's bin/lcm-logger is a wrapper whose child outlives a terminate()).
import lcm as _lcm_pkg  # noqa: E402
logger_bin = os.path.realpath(os.path.join(os.path.dirname(_lcm_pkg.__file__), "..", "bin", "lcm-logger"))
logger = subprocess.Popen([logger_bin, f"--lcm-url={URL}", log],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
emu = subprocess.Popen([PY, "-m", "pmilc_tools.rig_emulator", "--rate-hz", "1000", "--duration", "200",
                        "--can", f"pmilc_unix:{sock}", "--exit-when-host-leaves", "--load-N", str(LOAD_N),
                        "--valve-tau-ms", str(LAG_MS), "--force-scale", str(F_S), "--spring-scale", str(K_S),
                        "--damping-scale", str(B_S), "--noise-counts", "13", "--quiet"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
time.sleep(1.0)
t0 = time.monotonic()
d = subprocess.run([PMILCD, "--config", cfg, "--identify", "--lcm-url", URL], capture_output=True, text=True, timeout=150)
print(f"pmilcd --identify: {time.monotonic() - t0:.1f} s, exit {d.returncode}\n{d.stdout}{d.stderr}", flush=True)
time.sleep(0.5)
logger.terminate()
logger.wait(timeout=10)
try:
    emu_out, _ = emu.communicate(timeout=10)
except subprocess.TimeoutExpired:
    emu.kill()
    emu_out, _ = emu.communicate()
check(d.returncode == 0, "pmilcd --identify exits 0")
check("experiment complete" in d.stdout and "trips 0" in d.stdout, "the experiment ran to its end without a trip")
check(not os.path.exists(os.path.join(WORK, "state")), "no state directory or file written (learned buffers untouched)")

# The constraints held in every logged tick (the log's own STATE messages).
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lcm  # noqa: E402
from pmilc_lcm import pmilc_state_t  # noqa: E402
x1max = x2max = 0.0
n = 0
for e in lcm.EventLog(log, "r"):
    if e.channel == "PMILC_STATE":
        m = pmilc_state_t.decode(e.data)
        x1max, x2max, n = max(x1max, abs(m.x1_measured)), max(x2max, abs(m.x2)), n + 1
print(f"log: {n} STATE, max|x1| {1e3 * x1max:.1f} mm, max|x2| {x2max:.3f} m/s")
check(n > 30000, f"the log holds the run ({n} STATE messages)")
check(x1max < 0.05 and x2max < 0.1, "|x1| < ks1 = 50 mm and |x2| < ks2 = 0.1 m/s throughout")

toml_path, svg = os.path.join(WORK, "model.toml"), os.path.join(WORK, "fit.svg")
t0 = time.monotonic()
r = subprocess.run([IDENT, log, "--toml", toml_path, "--plot", svg], capture_output=True, text=True, timeout=60)
print(f"pmilc-identify: {time.monotonic() - t0:.1f} s, exit {r.returncode}\n{r.stdout}{r.stderr}", flush=True)
check(r.returncode == 0, "pmilc-identify exits 0")
if r.returncode == 0:
    m = tomllib.load(open(toml_path, "rb"))["model"]
    truth = {"force": ((0.0024, -146.8), F_S), "spring_low": ((-0.205, 39542.0), K_S),
             "spring_high": ((0.025, 1819.6), K_S), "damping_inflation": ((-1.52e-4, 2829.76), B_S),
             "damping_deflation": ((-1.25e-3, 3068.4), B_S)}
    for key, ((a, b), s) in truth.items():
        lo, hi = (1.3e5, 1.7e5) if key == "spring_low" else (1.3e5, 5.5e5)
        err = max(abs((m[key][0] * P + m[key][1]) / (s * (a * P + b)) - 1) for P in (lo, (lo + hi) / 2, hi))
        check(err < 0.03, f"{key}: within {100 * err:.2f} % of the emulator's (< 3 %)")
    lag_ms = 1e3 * m["valve_lag_s"]
    check(abs(lag_ms - LAG_MS) < 2.0, f"valve lag {lag_ms:.2f} ms vs {LAG_MS} ms (within 2 ms)")
    check(abs(m["spring_switch_Pa"] - 1.75528e5) < 3e3, f"spring switch {m['spring_switch_Pa']:.0f} Pa (within 3 kPa)")
    check(os.path.getsize(svg) > 1000, "the figure is written")
    # The identified [model] is a valid section of the rig's config: pmilcd reads it (and checks the reference
    # against it) — --trials 0 would run forever, so a bad backend link stops it at configure() instead.
    with open(cfg) as f:
        text = f.read()
    with open(os.path.join(WORK, "with-model.toml"), "w") as f:
        f.write(text + "\n" + open(toml_path).read())
    v = subprocess.run([PMILCD, "--config", os.path.join(WORK, "with-model.toml"), "--link", f"unix:{WORK}/none.sock",
                        "--lcm-url", "memq://", "--trials", "1"], capture_output=True, text=True, timeout=60)
    check("config error" not in v.stderr and "infeasible" not in v.stderr,
          f"pmilcd accepts the config with the identified [model] (stopped at the missing link: {v.stderr.strip()[:120]})")
sys.exit(0 if check.ok else 1)
