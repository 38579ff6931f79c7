"""Shared by the pmilcd ↔ pmilc-rig drivers (daemon_hw_cases.py, daemon_hw_faults.py): the
check printer, the per-case work dir and config (link rewritten), the emulator process."""
import functools
import os
import re
import shutil
import subprocess


class Checks:
    def __init__(self):
        self.ok = True

    def __call__(self, cond, msg):
        print(("ok   " if cond else "FAIL ") + msg, flush=True)
        self.ok = self.ok and bool(cond)


def prepare(config, work, link, edits=()):
    """Fresh work dir; the config with link = "lcm" or "unix:<work>/rig.sock" (and extra (regex, repl) edits).
    -> (config path, socket path)."""
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    sock = os.path.join(work, "rig.sock")
    with open(config) as f:
        text = f.read()
    text = re.sub(r'^link = .*$', 'link = "lcm"' if link == "lcm" else f'link = "unix:{sock}"', text, flags=re.M)
    for pattern, repl in edits:
        text = re.sub(pattern, repl, text, flags=re.M)
    cfg = os.path.join(work, "daemon-hw.toml")
    with open(cfg, "w") as f:
        f.write(text)
    return cfg, sock


@functools.cache
def realtime_allowed():
    """True when processes started from here may run SCHED_FIFO (root or CAP_SYS_NICE): probed once, with chrt."""
    if os.environ.get("PMILC_TEST_NO_RT") == "1":
        return False
    try:
        return subprocess.run(["chrt", "-f", "1", "true"], capture_output=True, timeout=10).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def rt_prefix(priority):
    """Command prefix that starts a process (all its threads) at SCHED_FIFO priority, or [] when not allowed."""
    return ["chrt", "-f", str(priority)] if realtime_allowed() else []


def start_emulator(py, link, sock, url, faults=()):
    """pmilc-rig at 1 kHz on the unix link (leaves with the host) or LCM; stdout+stderr piped.
    At SCHED_FIFO 70 where allowed: it stands in for the rig's I/O node, a real-time device."""
    cmd = rt_prefix(70) + [py, "-m", "pmilc_tools.rig_emulator", "--rate-hz", "1000", "--duration", "60"]
    cmd += ["--lcm", url] if link == "lcm" else ["--can", f"pmilc_unix:{sock}", "--exit-when-host-leaves"]
    for f in faults:
        cmd += ["--fault", f]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop_emulator(p, link):
    """-> its output. The unix node leaves by itself when the host hangs up; the LCM node is told to."""
    if link == "lcm":
        p.terminate()
    try:
        out, _ = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        out, _ = p.communicate()
    return out
