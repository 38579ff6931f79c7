"""pmilc-report as a user runs it: the venv's console script, a clean environment (no PYTHONPATH,
no PMILC_* variables), on the recorded log (fixture ecosystem_log). It must find the generated
LCM types by itself (pmilc_tools/lcm_types.py) and write the report.

usage: report_clean_env.py VENV_BIN LOG WORKDIR
"""
import os
import subprocess
import sys

venv_bin, log, work = sys.argv[1:4]
out = os.path.join(work, "report-clean-env")
env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), "MPLBACKEND": "Agg"}
r = subprocess.run([os.path.join(venv_bin, "pmilc-report"), log, "--out", out], env=env, cwd="/",
                   capture_output=True, text=True, timeout=120)
print(r.stderr.strip())
ok = r.returncode == 0 and os.path.getsize(os.path.join(out, "report.html")) > 10000
print(("ok   " if ok else "FAIL ") + f"pmilc-report with a clean env: exit {r.returncode}, report.html written")
err_png = os.path.join(out, "error.png")
ok2 = ok and os.path.getsize(err_png) > 5000  # z1(t) [mm] with ±kb1 (issue 18 finding 9)
print(("ok   " if ok2 else "FAIL ") + "the tracking-error figure error.png is written")
ok = ok and ok2
sys.exit(0 if ok else 1)
