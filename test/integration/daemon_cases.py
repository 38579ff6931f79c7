"""pmilcd integration cases (one per ctest test): run the real daemon binary on the
short-trial scenario and check what an operator would see — the live table, exit codes,
one-line messages, the state file on disk.

usage: daemon_cases.py CASE PMILCD CONFIG_DIR WORK_DIR
"""
import hashlib
import os
import re
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import driver_util  # noqa: E402
from driver_util import fail  # noqa: E402

CASE, PMILCD, CFG_DIR, WORK = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
os.makedirs(WORK, exist_ok=True)  # a case run alone (ctest -R) must not depend on another having created it
CONFIG = os.path.join(CFG_DIR, "short-trial.toml")
ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)")


def fresh_dir(name):
    return driver_util.fresh_dir(WORK, name)


def run(args, timeout=60):
    return subprocess.run([PMILCD] + args, capture_output=True, text=True, timeout=timeout)


def rows(text):
    """trial -> max|z1| from the live table."""
    out = {}
    for line in text.splitlines():
        m = ROW.match(line)
        if m:
            out[int(m.group(1))] = float(m.group(2))
    return out


def start(args):
    return subprocess.Popen([PMILCD] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)


def wait_for_row(p, trial, timeout=30.0):
    """Reads the table until the row of `trial`; returns the rows seen."""
    seen = {}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if not line:
            break
        m = ROW.match(line)
        if m:
            seen[int(m.group(1))] = float(m.group(2))
            if int(m.group(1)) == trial:
                return seen
    p.kill()
    fail(f"no table row for trial {trial} (saw {seen})")


def one_line(stderr, must_contain):
    lines = [l for l in stderr.splitlines() if l.strip()]
    if len(lines) != 1:
        fail(f"expected exactly one line on stderr, got {lines}")
    if must_contain not in lines[0]:
        fail(f"expected '{must_contain}' in: {lines[0]}")


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def case_resume():
    # SIGTERM after trial 5, restart: resumes at trial 6 from the saved buffers. PD-ILC on
    # this plant: trial 1 max|z1| = 1e-2 m (u = 0), trial 5 ≈ 3e-5 m. A resumed trial 6
    # must be within 10 % of the trial-1→5 improvement of trial 5, and below 10 % of trial 1
    # (a restart from zero would repeat trial 1's 1e-2 m exactly, as u_ilc = 0 again).
    sd = fresh_dir("resume")
    p = start(["--config", CONFIG, "--state-dir", sd])
    seen = wait_for_row(p, 5)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=20)
    if p.returncode != 0:
        fail(f"SIGTERM: exit {p.returncode}: {err}")
    if "pmilcd: stopped after" not in out:
        fail(f"no final summary line: {out}")
    r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "1"])
    if r.returncode != 0:
        fail(f"restart: exit {r.returncode}: {r.stderr}")
    if "resumed from" not in r.stderr:
        fail(f"restart did not resume: {r.stderr}")
    after = rows(r.stdout)
    # The daemon may have finished trial 6 before the signal landed: then it resumes at 7.
    nxt = max(k for k in after)
    last = nxt - 1
    if nxt not in (6, 7) or f"(buffers of trial {last}), next trial {nxt}" not in r.stderr:
        fail(f"resumed at trial {nxt}, expected 6 (or 7 if trial 6 completed before SIGTERM): {r.stderr}")
    e1, e5, e6 = seen[1], seen[5], after[nxt]
    print(f"trial 1 {e1:.3e} m, trial 5 {e5:.3e} m, resumed trial {nxt} {e6:.3e} m (previous {last})")
    if not (e6 < 0.1 * e1 and abs(e6 - e5) < 0.1 * (e1 - e5)):
        fail("resumed trial's error is not close to trial 5's")


def case_sigkill():
    # SIGKILL at some point of a run (mid-trial, maybe mid-save): the state file must load.
    sd = fresh_dir("sigkill")
    for delay in (0.0, 0.13, 0.29, 0.41):
        p = start(["--config", CONFIG, "--state-dir", sd, "--quiet"])
        # Past at least two trial boundaries (T = 0.5 s): 1.2 s after the start was not, under stress-ng
        # beside 6 builds (issue 17: start-up alone took longer, no state file yet): the host's pace. So
        # first the file of this run's first save (bounded), then the same 0.7 s + delay.
        f, t_end = os.path.join(sd, "learning.state"), time.monotonic() + 30.0
        m0 = os.stat(f).st_mtime_ns if os.path.exists(f) else None
        while time.monotonic() < t_end and p.poll() is None and \
                (not os.path.exists(f) or os.stat(f).st_mtime_ns == m0):
            time.sleep(0.01)
        time.sleep(0.7 + delay)
        p.kill()
        p.communicate(timeout=10)
        r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "1", "--quiet"])
        if r.returncode != 0 or "resumed from" not in r.stderr:
            fail(f"after SIGKILL (+{delay} s): exit {r.returncode}: {r.stderr}")
    print("state file loadable after every SIGKILL")


def case_corrupt():
    sd = fresh_dir("corrupt")
    r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "2", "--quiet"])
    if r.returncode != 0:
        fail(r.stderr)
    f = os.path.join(sd, "learning.state")
    with open(f, "r+b") as h:  # flip one bit in the payload
        h.seek(200)
        b = h.read(1)
        h.seek(200)
        h.write(bytes([b[0] ^ 0x01]))
    before = sha(f)
    r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "1"])
    if r.returncode != 2:
        fail(f"corrupted file: exit {r.returncode}, expected 2")
    one_line(r.stderr, "state file rejected (corrupted)")
    if sha(f) != before:
        fail("the corrupted file was changed")
    r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "1", "--fresh", "--quiet"])
    if r.returncode != 0:
        fail(f"--fresh: exit {r.returncode}: {r.stderr}")
    kept = [n for n in os.listdir(sd) if n.startswith("learning.state.corrupt-")]
    if len(kept) != 1 or sha(os.path.join(sd, kept[0])) != before:
        fail(f"--fresh did not keep the corrupted file as *.corrupt-<time>: {os.listdir(sd)}")
    print("corrupted: rejected, untouched, kept on --fresh")


def case_mismatch():
    sd = fresh_dir("mismatch")
    r = run(["--config", CONFIG, "--state-dir", sd, "--trials", "1", "--quiet"])
    if r.returncode != 0:
        fail(r.stderr)
    f = os.path.join(sd, "learning.state")
    before = sha(f)
    other = os.path.join(sd, "..", "mismatch-other.toml")
    with open(CONFIG) as src, open(other, "w") as dst:  # T = 1 s at 1 Hz: N = 1000, not 500
        dst.write(src.read().replace("frequency_Hz = 2.0", "frequency_Hz = 1.0").replace("T_s = 0.5 ", "T_s = 1.0 "))
    r = run(["--config", other, "--state-dir", sd, "--trials", "1"])
    if r.returncode != 2:
        fail(f"mismatch: exit {r.returncode}, expected 2: {r.stderr}")
    one_line(r.stderr, "state file refused (written for other settings)")
    if sha(f) != before:
        fail("the refused file was changed")
    print("mismatching: refused with one line, file untouched")


def case_bad_input():
    sd = os.path.join(WORK, "bad-input-never-created")
    shutil.rmtree(sd, ignore_errors=True)
    bad = os.path.join(WORK, "bad-unknown-key.toml")
    with open(CONFIG) as src, open(bad, "w") as dst:
        dst.write(src.read().replace("[daemon]\n", "[daemon]\nspeed = 3\n"))
    cases = [
        (["--config", CONFIG, "--bogus"], "--bogus"),
        (["--trials", "3"], "--config"),
        (["--config", CONFIG, "--trials", "-1"], "--trials"),
        (["--config", CONFIG, "--backend", "can"], "--backend"),
        (["--config", CONFIG, "--backend", "hw"], "hw backend"),
        (["--config", CONFIG, "--priority", "99"], "--priority"),
        (["--config", os.path.join(WORK, "no-such.toml")], "no-such.toml"),
        (["--config", bad], "daemon.speed"),
    ]
    for args, needle in cases:
        r = run(args + ["--state-dir", sd])
        if r.returncode != 2:
            fail(f"{args}: exit {r.returncode}, expected 2")
        one_line(r.stderr, needle)
        if r.stdout.strip():
            fail(f"{args}: wrote to stdout: {r.stdout}")
        if os.path.exists(sd):
            fail(f"{args}: created the state directory")
    print(f"{len(cases)} bad inputs: exit 2, one line, nothing on disk")


{"resume": case_resume, "sigkill": case_sigkill, "corrupt": case_corrupt, "mismatch": case_mismatch,
 "bad_input": case_bad_input}[CASE]()
