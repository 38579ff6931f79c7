"""One link syntax (issue 18 finding 5): pmilcd --link SPEC and pmilc-rig --link/--can SPEC.

  bad     every malformed spec → exit 2 and exactly one stderr line, no traceback, in both programs
  run     pmilc-rig --link unix:<sock> and pmilcd --config daemon-hw.toml --link unix:<sock> (the
          config names another socket: the override must win) run 2 trials to a clean exit

usage: link_cli_cases.py bad|run PMILCD PYTHON CONFIG WORKDIR
"""
import os
import shutil
import subprocess
import sys

from hw_case_common import Checks

case, pmilcd, py, config, work = sys.argv[1:6]
check = Checks()
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)


def one_line_exit2(cmd, what):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    check(r.returncode == 2, f"{what}: exit {r.returncode} (want 2)")
    check(len(lines) == 1 and "Traceback" not in r.stderr, f"{what}: one stderr line: {r.stderr.strip()!r}")


if case == "bad":
    rig = [py, "-m", "pmilc_tools.rig_emulator", "--duration", "1", "--quiet"]
    for spec in ("can0", "unix:", "socketcan:", "lcm:x", ""):
        one_line_exit2([pmilcd, "--config", config, "--trials", "1", "--link", spec], f"pmilcd --link {spec!r}")
        one_line_exit2(rig + ["--link", spec], f"pmilc-rig --link {spec!r}")
    # python-can's own failures: an unknown interface (was: a traceback), a missing SocketCAN device
    one_line_exit2(rig + ["--can", "nosuchinterface:x"], "pmilc-rig --can nosuchinterface:x")
    one_line_exit2(rig + ["--can", "socketcan:pmilcnone0"], "pmilc-rig --can socketcan:pmilcnone0")
    one_line_exit2(rig + ["--link", "virtual:x"], "pmilc-rig --link virtual:x (--link is pmilcd's syntax only)")
elif case == "run":
    sock = os.path.join(work, "rig.sock")
    rig = subprocess.Popen([py, "-m", "pmilc_tools.rig_emulator", "--link", f"unix:{sock}", "--rate-hz", "1000",
                            "--duration", "60", "--exit-when-host-leaves"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        d = subprocess.run([pmilcd, "--config", config, "--link", f"unix:{sock}", "--trials", "2", "--quiet",
                            "--state-dir", os.path.join(work, "state"), "--lcm-url", "memq://"],
                           capture_output=True, text=True, timeout=60)
        out, _ = rig.communicate(timeout=20)
    finally:
        if rig.poll() is None:
            rig.kill()
    print(d.stderr + out)
    check(d.returncode == 0, f"pmilcd exit {d.returncode} (want 0)")
    check("hw link: samples=" in d.stderr and "hw link: samples=0 " not in d.stderr, "pmilcd read samples on the hw link")
    check(f"node on unix:{sock}" in out and rig.returncode == 0, "pmilc-rig served unix:<sock> and left with the host")
else:
    sys.exit(f"unknown case {case}")
sys.exit(0 if check.ok else 1)
