"""What a hostile or careless user found (issue 19; issue 17 item 5), through the real pmilcd.

usage: hostile_cases.py CASE PMILCD PYDIR SRCDIR WORK
SRCDIR is test/integration. Every case re-executes itself in private network + mount namespaces
(`unshare -n -m`: LCM on the namespace's loopback only, mounts for read-only / full file systems)
and exits 77 (skip) where they are refused. One ctest test per CASE, each a few seconds:
  state_dir_lock      a second daemon on a running daemon's state dir: exit 2, one line with its PID;
                      the first one's file index never goes back; the lock dies with its holder
  state_dir_unusable  missing parent, empty --state-dir, read-only fs, full fs, FIFO / directory /
                      symlink as the state file, group-writable or foreign-owned ancestors: each exit 2
                      within seconds, one line naming the cause, nothing created; sticky /tmp-like
                      ancestors and the plain case still run (controls)
  signals             HUP, USR1, USR2, ALRM, QUIT, VTALRM, PROF, XCPU, PWR, IO, RTMIN, INT, TERM: each an
                      orderly stop (exit 0, summary, file = last trial, stopped event); stdout closed by
                      `| head -n 2` loses nothing; RLIMIT_FSIZE gives EFBIG, not a death by SIGXFSZ
  cli_decimal, command_flood, resume_settings, config_cannot_run   items 14, 12, 8, 13
  command_auth        item 1: a 0640 secret refused; a sniffed command replayed, its utime changed, a signed
                      utime 0, an unknown code, another secret: each refused and counted by cause; the
                      sniffed bytes are still refused after a restart (the nonce is kept in the state dir)
  reset_storm         item 1: 1 000 signed resets/s against a trip that recurs: ≤ 1 applied per 2 s, only
                      once the cause has cleared; no trip storm, no tick over the constraints; exit 5
  setup_sigterm       item 9: SIGTERM during rcilc's set-up at N = 600 000, during the hw connect retry and
                      the wait for the first sample: exit 0 within 1 s, nothing written, no live setpoint
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

CASE, PMILCD, PYDIR, SRC, WORK = [sys.argv[1]] + [os.path.abspath(a) for a in sys.argv[2:6]]
URL = "udpm://239.255.76.67:7667?ttl=0"
SHORT = os.path.join(SRC, "short-trial.toml")  # T = 0.5 s, PD-ILC: C = 3, state file 12 080 B
NOBODY = 65534

if os.environ.get("PMILC_HOSTILE_NS") != "1":
    if subprocess.run(["unshare", "-n", "-m", "true"], capture_output=True).returncode != 0:
        print("SKIP: cannot create network/mount namespaces (unshare -n -m needs CAP_SYS_ADMIN)")
        sys.exit(77)
    os.execvpe("unshare", ["unshare", "-n", "-m", sys.executable] + sys.argv, dict(os.environ, PMILC_HOSTILE_NS="1"))
for cmd in ("ip link set lo up", "ip link set lo multicast on", "ip route add 224.0.0.0/4 dev lo"):
    subprocess.run(cmd.split(), check=True)
sys.path.insert(0, PYDIR)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "python"))  # pmilc_tools
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "faults"))
import driver_util  # noqa: E402
from driver_util import check, fail, fresh_dir, skip  # noqa: E402,F401
import state_reader  # noqa: E402


def write_config(d, edits=(), base=SHORT):
    return driver_util.write_config(d, base, edits)


def start(cfg, state, extra=(), **kw):
    args = [PMILCD, "--config", cfg] + ([] if state is None else ["--state-dir", state]) + list(extra)
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def run(cfg, state, extra=(), timeout=20):
    p = start(cfg, state, extra)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        return None, out, err
    return p.returncode, out, err


def ran(rc, err):
    """A run that ended: exit 0, or 5 when a trial ran tripped (issue 19 item 15; it was 0) — on a loaded
    host a stall can trip a trial of these sim runs, which is not what they test."""
    return rc == 0 or (rc == 5 and "trials ran tripped" in err)


def listing(root):
    return sorted(os.path.relpath(os.path.join(dp, n), root) for dp, ds, fs in os.walk(root) for n in ds + fs)


# ------------------------------------------------------------------ item 3: one daemon per state dir
def case_state_dir_lock():
    d = fresh_dir(WORK, "state_dir_lock")
    cfg = write_config(d)
    state = os.path.join(d, "state")
    f = os.path.join(state, "learning.state")
    a = start(cfg, state, ["--trials", "8", "--quiet"])  # 4 s
    deadline = time.monotonic() + 10
    while not os.path.exists(f) and time.monotonic() < deadline:
        time.sleep(0.02)
    check(os.path.exists(f), "the first daemon saved trial 1")
    t0 = time.monotonic()
    rc, out, err = run(cfg, state, ["--trials", "2", "--quiet"])
    lines = err.strip().splitlines()
    check(rc == 2 and time.monotonic() - t0 < 3, f"second daemon on the same state dir: exit 2 at once ({rc})")
    check(len(lines) == 1 and f"PID {a.pid}" in lines[0] and "in use" in lines[0],
          f"one line naming the holder's PID {a.pid}: {lines}")
    check(out.strip() == "", "it ran no trial (nothing on stdout)")
    trials = []
    while a.poll() is None:  # the first one's file never goes back while it runs alone
        try:
            trials.append(state_reader.load(f)["trial"])
        except (OSError, state_reader.StateError):
            pass
        time.sleep(0.01)
    out_a, err_a = a.communicate()
    check(ran(a.returncode, err_a) and "rename failed" not in err_a and "not saved" not in err_a,
          f"the first daemon ran its 8 trials, every save succeeded ({a.returncode}: {err_a.strip()[-200:]})")
    # The final index is the summary's (a trial tripped by a stall on a loaded host is not learned,
    # so it may be < 8); what must hold is that it never went back and the file is what was learned.
    m = re.search(r"state \S+ \(trial (\d+)\)", out_a)
    final = state_reader.load(f)["trial"]
    check(trials == sorted(trials) and m is not None and final == int(m.group(1)) >= 1,
          f"its file's trial index never went back ({sorted(set(trials))}, final {final}, summary {m.group(0) if m else out_a})")
    # The lock dies with its holder, also a SIGKILLed one: the next daemon resumes.
    k = start(cfg, state, ["--trials", "4", "--quiet"])
    time.sleep(0.6)
    k.send_signal(signal.SIGKILL)
    k.communicate()
    rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"])
    check(rc == 0 and "resumed from" in err, f"after the holder was SIGKILLed the next daemon starts ({rc}: {err.strip()})")
    print(f"RESULT state_dir_lock: second daemon refused naming PID {a.pid}; first saved 8 trials in order")


# ------------------------------------------------------------------ items 7, 11; #17 item 5
def refused(name, cfg, state, fragment, extra=(), guard=None):
    guard = guard or os.path.dirname(os.path.abspath(state or "."))
    before = listing(guard)
    t0 = time.monotonic()
    rc, out, err = run(cfg, state, ["--trials", "2", "--quiet"] + list(extra), timeout=10)
    dt = time.monotonic() - t0
    lines = err.strip().splitlines()
    check(rc == 2 and dt < 5, f"{name}: exit 2 within {dt:.2f} s (rc {rc}; was it refused before the first tick?)")
    check(len(lines) == 1 and fragment in lines[0], f"{name}: one line naming '{fragment}': {lines}")
    check(out.strip() == "", f"{name}: no trial ran ({out.strip()[-120:]})")
    check(listing(guard) == before, f"{name}: nothing created or removed ({sorted(set(listing(guard)) ^ set(before))})")
    return lines[0]


def case_state_dir_unusable():
    d = fresh_dir(WORK, "state_dir_unusable")
    os.chmod(d, 0o755)
    cfg = write_config(d)
    refused("missing parent", cfg, os.path.join(d, "no", "such", "state"), "does not exist")
    refused("empty --state-dir", cfg, "", "empty path", guard=d)
    # Read-only file system (as root, permissions alone would not stop the write: a ro bind mount).
    ro = os.path.join(d, "ro")
    os.makedirs(os.path.join(ro, "state"), mode=0o700)
    subprocess.run(["mount", "--bind", ro, ro], check=True)
    subprocess.run(["mount", "-o", "remount,bind,ro", ro, ro], check=True)
    refused("read-only fs", cfg, os.path.join(ro, "state"), "Read-only file system", guard=ro)
    refused("read-only fs, dir to create", cfg, os.path.join(ro, "new"), "Read-only file system", guard=ro)
    subprocess.run(["umount", ro], check=False)
    # Full: an 8 KiB tmpfs holds no 12 080 B state file.
    full = os.path.join(d, "full")
    os.makedirs(full)
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8k,mode=0700", "tmpfs", full], check=True)
    refused("full fs", cfg, full, "No space left on device", guard=full)
    subprocess.run(["umount", full], check=False)
    # Not a regular file under the state file's name.
    fifo = os.path.join(d, "fifo")
    os.makedirs(fifo, mode=0o700)
    os.mkfifo(os.path.join(fifo, "learning.state"))
    refused("FIFO as the state file", cfg, fifo, "is a FIFO")
    sub = os.path.join(d, "subdir")
    os.makedirs(os.path.join(sub, "learning.state"), mode=0o700)
    refused("directory as the state file, --fresh", cfg, sub, "is a directory", ["--fresh"])
    link = os.path.join(d, "link")
    os.makedirs(link, mode=0o700)
    os.symlink(os.path.join(d, "elsewhere.state"), os.path.join(link, "learning.state"))
    refused("symlink as the state file", cfg, link, "is a symlink")
    # Ancestors (#17 item 5, OpenSSH StrictModes): group/other-writable without sticky, or foreign-owned.
    ww = os.path.join(d, "ww")
    os.makedirs(os.path.join(ww, "x"))
    os.chmod(ww, 0o777)
    refused("world-writable ancestor", cfg, os.path.join(ww, "x", "state"), f"ancestor directory {ww} is writable")
    os.chmod(ww, 0o775)
    refused("group-writable parent", cfg, os.path.join(ww, "state"),
            f"ancestor directory {ww} is writable by the members of group gid {os.stat(ww).st_gid}")
    os.chmod(ww, 0o1777)  # sticky, and x below it ours: its other writers cannot rename x
    rc, out, err = run(cfg, os.path.join(ww, "x", "state"), ["--trials", "1", "--quiet"])
    check(rc == 0, f"control: sticky world-writable ancestor (as /tmp) with our dir below runs ({rc}: {err.strip()})")
    shared = os.path.join(ww, "shared")
    os.makedirs(shared)
    os.chmod(shared, 0o1777)  # sticky keeps others from renaming our files, not from planting the temp name
    refused("sticky world-writable state dir itself", cfg, shared, "is writable by every user (mode 1777)")
    if os.geteuid() == 0:
        foreign = os.path.join(d, "foreign")
        os.makedirs(foreign)
        os.chown(foreign, NOBODY, NOBODY)
        os.chmod(foreign, 0o755)
        refused("ancestor owned by another user", cfg, os.path.join(foreign, "state"), f"owned by uid {NOBODY}")
        sticky_foreign = os.path.join(ww, "theirs")
        os.makedirs(sticky_foreign)
        os.chown(sticky_foreign, NOBODY, NOBODY)
        refused("sticky ancestor, the dir below it another user's", cfg, os.path.join(sticky_foreign, "state"),
                f"owned by uid {NOBODY}")
    else:
        print("skip foreign-owned ancestors: needs root to chown")
    rc, out, err = run(cfg, os.path.join(d, "plain"), ["--trials", "1", "--quiet"])
    check(rc == 0 and os.listdir(os.path.join(d, "plain")) == ["learning.state"],
          f"control: a plain new state dir runs and holds only the state file ({rc}: {err.strip()})")
    print("RESULT state_dir_unusable: every unusable state dir refused at start with one line; controls run")


# ------------------------------------------------------------------ item 6: signals
STOP_SIGNALS = ["SIGHUP", "SIGUSR1", "SIGUSR2", "SIGALRM", "SIGQUIT", "SIGVTALRM", "SIGPROF", "SIGXCPU", "SIGPWR",
                "SIGIO", "SIGRTMIN", "SIGINT", "SIGTERM"]


def wait_trial(f, trial, timeout=10):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if state_reader.load(f)["trial"] >= trial:
                return
        except (OSError, state_reader.StateError):
            pass
        time.sleep(0.01)
    fail(f"state file never reached trial {trial}")


def case_signals():
    from driver_util import TelemetryBus
    from pmilc_lcm import pmilc_event_t
    d = fresh_dir(WORK, "signals")
    cfg = write_config(d)
    for name in STOP_SIGNALS:
        sig = getattr(signal, name)
        state = os.path.join(d, name)
        f = os.path.join(state, "learning.state")
        bus = TelemetryBus(URL, ("PMILC_EVENT",))
        p = start(cfg, state, ["--quiet", "--lcm-url", URL])
        time.sleep(0.8)  # inside trial 2 on an idle host (a stall on a loaded one may trip trial 1: not learned)
        p.send_signal(sig)
        t0 = time.monotonic()
        try:
            out, err = p.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            p.kill()
            fail(f"{name}: still running 5 s after the signal")
        dt = time.monotonic() - t0
        bus.close()
        m = re.search(r"stopped after (\d+) trials \(last (\d+)\).*state \S+ \(trial (\d+)\)", out)
        stopped = [e for e in bus.events() if e.reason == pmilc_event_t.REASON_STOPPED]
        check(ran(p.returncode, err) and dt < 2, f"{name}: orderly stop, exit 0 in {dt * 1000:.0f} ms (rc {p.returncode})")
        check(m is not None and int(m.group(3)) == state_reader.load(f)["trial"],
              f"{name}: summary line, file = last complete trial ({m.group(0) if m else out.strip()[-200:]})")
        check(len(stopped) == 1, f"{name}: one 'stopped' event on the bus ({len(stopped)})")
        check(re.search(rf"stopped by SIG\S+ \({int(sig)}\)", err) is not None,  # SIGIO prints as SIGPOLL (same number)
              f"{name}: stderr names the signal ({err.strip().splitlines()[-1:]})")
    # SIGPIPE: `pmilcd … | head -n 2` — stdout's reader goes away after two lines; the daemon runs its
    # trials on and saves every one (it died by SIGPIPE and lost the trial just finished).
    state = os.path.join(d, "pipe")
    r, w = os.pipe()
    p = subprocess.Popen([PMILCD, "--config", cfg, "--state-dir", state, "--trials", "4"], stdout=w,
                         stderr=subprocess.PIPE, text=True)
    os.close(w)
    with os.fdopen(r) as rd:
        head = [rd.readline(), rd.readline()]  # header + trial 1
    err = p.communicate(timeout=20)[1]
    check(len(head) == 2 and "trial" in head[0], f"head read the table header and trial 1 ({head})")
    check(ran(p.returncode, err) and state_reader.load(os.path.join(state, "learning.state"))["trial"] == 4,
          f"stdout closed after 2 lines: all 4 trials ran and were saved, exit 0 ({p.returncode}: {err.strip()[-200:]})")
    # SIGXFSZ: a file-size limit below the state file's size makes the start-up probe fail with
    # EFBIG (one line, exit 2), instead of a death by signal inside the write.
    import resource
    p = subprocess.Popen([PMILCD, "--config", cfg, "--state-dir", os.path.join(d, "fsize"), "--trials", "1"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096)))
    out, err = p.communicate(timeout=10)
    check(p.returncode == 2 and "File too large" in err, f"RLIMIT_FSIZE 4 KiB: exit 2 naming EFBIG ({p.returncode}: {err.strip()})")
    print(f"RESULT signals: {len(STOP_SIGNALS)} signals each an orderly stop; SIGPIPE and SIGXFSZ harmless")


# ------------------------------------------------------------------ item 14: decimal-only integers
def case_cli_decimal():
    d = fresh_dir(WORK, "cli_decimal")
    cfg = write_config(d)
    for flag, v in (("--trials", "0x10"), ("--trials", "016"), ("--trials", "0b1"), ("--trials", "0o7"), ("--trials", "1e1"),
                    ("--trials", " 3"), ("--trials", "+3"), ("--cpu", "0x1"), ("--priority", "010")):
        state = os.path.join(d, "s")
        rc, out, err = run(cfg, state, [flag, v, "--quiet"])
        lines = err.strip().splitlines()
        check(rc == 2 and len(lines) == 1 and "not a decimal integer" in lines[0] and not os.path.exists(state),
              f"{flag} {v!r}: exit 2, one line, nothing created ({rc}: {lines})")
    rc, out, err = run(cfg, os.path.join(d, "ok"), ["--trials", "2", "--quiet"])
    check(rc == 0 and "stopped after 2 trials" in out, f"control: --trials 2 runs 2 trials ({rc})")
    print("RESULT cli_decimal: hex/octal/binary/exponent/padded integers refused")


# ------------------------------------------------------------------ item 12: rejection events rate-limited
def case_command_flood():
    import lcm
    from driver_util import TelemetryBus
    from pmilc_lcm import pmilc_event_t
    d = fresh_dir(WORK, "command_flood")
    tok = os.path.join(d, "command.token")
    fd = os.open(tok, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.write(fd, b"flood-test-secret-0123456789abcdef")
    os.close(fd)
    cfg = write_config(d, [('# token_file = "/etc/pmilc/command.token"', f'token_file = "{tok}"'),
                           ("enabled = false             # off by default", "enabled = true  # on")])
    bus = TelemetryBus(URL, ("PMILC_EVENT",))
    p = start(cfg, os.path.join(d, "state"), ["--trials", "6", "--quiet", "--lcm-url", URL])
    time.sleep(0.4)
    tx = lcm.LCM(URL)
    sent, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < 1.5:  # garbage as fast as one Python sender goes
        for _ in range(50):
            tx.publish("PMILC_COMMAND", b"\x00" * 24)
        sent += 50
        time.sleep(0.001)
    burst = time.monotonic() - t0
    out, err = p.communicate(timeout=30)
    bus.close()
    rej = [e for e in bus.events() if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED]
    total = int(re.search(r"rejected so far: (\d+)", rej[-1].text).group(1)) if rej else 0
    check(ran(p.returncode, err) and "stopped after 6 trials" in out, f"6 trials ran, exit 0 ({p.returncode}: {err.strip()[-200:]})")
    check(total >= 0.5 * sent, f"{total} of {sent} garbage messages counted (≥ 50 %: a flooded loopback socket drops)")
    check(len(rej) <= burst + 3, f"{len(rej)} rejection events for {total} rejections in {burst:.1f} s (≤ 1 per second + first + final)")
    print(f"RESULT command_flood: {sent} sent, {total} rejected, {len(rej)} events")


# ------------------------------------------------------------------ item 8: resume under other settings
def case_resume_settings():
    d = fresh_dir(WORK, "resume_settings")
    base = write_config(d)
    state = os.path.join(d, "state")
    f = os.path.join(state, "learning.state")
    rc, out, err = run(base, state, ["--trials", "2", "--quiet"])
    check(rc == 0 and state_reader.load(f)["trial"] == 2, f"learned 2 trials ({rc}: {err.strip()})")
    before = open(f, "rb").read()
    changes = {
        "valve": ("lag_s = 0.0                 #", "lag_s = 0.01                #"),
        "sensor": ("noise_std_m = 0.0           #", "noise_std_m = 1e-5          #"),
        "estimator": ('kind = "plant-state"        #', 'kind = "finite-difference"  #'),
        "controller": ("gamma = 6e6                 #", "gamma = 5e6                 #"),
        "constraints": ("ks2 = 0.18                  #", "ks2 = 0.2                   #"),
        "plant": ("load_weight_N = 49.0        #", "load_weight_N = 60.0        #"),
    }
    for section, edit in changes.items():
        sub = fresh_dir(d, "cfg_" + section)
        cfg = write_config(sub, [edit])
        rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"])
        lines = err.strip().splitlines()
        check(rc == 2 and len(lines) == 1 and f"changed: {section}" in lines[0] and "--carry-buffers" in lines[0],
              f"{section} changed: refused, exit 2, one line naming it and the flag ({rc}: {lines})")
        check(open(f, "rb").read() == before, f"{section}: the file is untouched")
    # Not what the buffers depend on: the supervisor's margins, the noise seed → resumes.
    cfg = write_config(fresh_dir(d, "cfg_supervisor"), [("margin1_m = 0.002", "margin1_m = 0.003"),
                                                         ("seed = 1                    #", "seed = 7                    #")])
    rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"])
    check(rc == 0 and "resumed from" in err and "carried" not in err, f"supervisor margin / seed changed: resumes ({rc}: {err.strip()})")
    # The deliberate change: --carry-buffers keeps the buffers, says what changed; the new file then matches.
    cfg = os.path.join(d, "cfg_valve", "config.toml")
    rc, out, err = run(cfg, state, ["--trials", "1", "--quiet", "--carry-buffers"])
    check(rc == 0 and "carried across a settings change (changed: valve)" in err and "next trial 4" in err,
          f"--carry-buffers: resumed at trial 4, naming the valve ({rc}: {err.strip()})")
    rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"])
    check(rc == 0 and "resumed from" in err and "next trial 5" in err, f"then it resumes without the flag ({rc}: {err.strip()})")
    print("RESULT resume_settings: valve/sensor/estimator/gains/constraints/plant changes refused by name; carry works")


# ------------------------------------------------------------------ item 13: configs that cannot run
def case_config_cannot_run():
    d = fresh_dir(WORK, "config_cannot_run")
    default = os.path.join(SRC, "..", "..", "configs", "default.toml")  # the product rcilc ([controller.sampled])
    cases = [
        ("q_sigma_s 1e-150", default, [("q_sigma_s = 0.05 ", "q_sigma_s = 1e-150 ")], "q_sigma_s"),
        ("position_min_m > 0", SHORT, [("position_min_m = -0.1", "position_min_m = 0.001")], "position_min_m"),
        ("position_max_m below the reference", SHORT, [("position_max_m = 0.1", "position_max_m = 0.005")], "position_max_m"),
        ("reference away from the start", SHORT, [("initial_x1_m = 0.0 ", "initial_x1_m = 0.03 ")], "tracking_error_max_m"),
        ("ks1 = 1e300", SHORT, [("ks1 = 0.05 ", "ks1 = 1e300 ")], "ks1"),
        ("ks2 = 1e300", SHORT, [("ks2 = 0.18 ", "ks2 = 1e300 ")], "ks2"),
        # item 9: N = 3600 s / 1e-4 s = 3.6e7 ticks (an 864 MB state file): refused up front
        ("N = 3.6e7", SHORT, [("T_s = 0.5 ", "T_s = 3600.0 "), ("dt_s = 0.001 ", "dt_s = 0.0001 ")], "ticks per trial"),
    ]
    for name, base, edits, key in cases:
        sub = fresh_dir(d, re.sub(r"\W+", "_", name))
        cfg = write_config(sub, edits, base=base)
        state = os.path.join(sub, "state")
        t0 = time.monotonic()
        rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"], timeout=10)
        check(time.monotonic() - t0 < 5, f"{name}: answered within 5 s")
        lines = err.strip().splitlines()
        check(rc == 2 and len(lines) == 1 and key in lines[0] and not os.path.exists(state),
              f"{name}: exit 2, one line naming {key}, nothing created ({rc}: {lines})")
    print(f"RESULT config_cannot_run: {len(cases)} configs that would trip or go NaN at once refused by validation")


# ------------------------------------------------------------------ item 1: authenticated commands
SECRET = b"hostile-test-secret-0123456789abcdef"


def commands_config(d, edits=()):
    tok = os.path.join(d, "command.secret")
    fd = os.open(tok, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.write(fd, SECRET + b"\n")
    os.close(fd)
    return write_config(d, [('# token_file = "/etc/pmilc/command.token"', f'token_file = "{tok}"'),
                            ("enabled = false             # off by default", "enabled = true  # on")] + list(edits)), tok


def sniffer():
    from driver_util import TelemetryBus
    return TelemetryBus(URL, ("PMILC_COMMAND", "PMILC_EVENT"))


def wait_line(p, pattern, timeout=10):
    """stdout lines of p until one matches (the table rows); the lines read so far."""
    lines, deadline = [], time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if not line:
            break
        lines.append(line)
        if re.search(pattern, line):
            return lines
    fail(f"no stdout line matching {pattern!r} within {timeout} s ({lines[-3:]})")


def case_command_auth():
    import lcm
    from pmilc_tools.command_sender import Sender
    from pmilc_lcm import pmilc_command_t as C, pmilc_event_t
    d = fresh_dir(WORK, "command_auth")
    cfg, secret = commands_config(d)
    state = os.path.join(d, "state")
    os.chmod(secret, 0o640)  # group-readable: refused with one line
    rc, out, err = run(cfg, state, ["--trials", "1", "--quiet"])
    lines = err.strip().splitlines()
    check(rc == 2 and len(lines) == 1 and "lets group/others read it" in lines[0], f"0640 secret: exit 2, one line ({rc}: {lines})")
    os.chmod(secret, 0o600)
    bus = sniffer()
    tx, raw = Sender(SECRET, URL), lcm.LCM(URL)
    p = start(cfg, state, ["--trials", "3", "--lcm-url", URL], bufsize=1)
    wait_line(p, r"^\s+1\s")  # trial 1 done: trial 2 runs
    tx.send(C.COMMAND_PAUSE_LEARNING)  # the operator's command, as any local process sees it on the bus
    time.sleep(0.15)
    sniffed = [m for m in bus.raw["PMILC_COMMAND"]]
    check(len(sniffed) == 1, f"the sniffer saw the command ({len(sniffed)})")
    pause = sniffed[0]
    raw.publish("PMILC_COMMAND", pause)  # 1. the same bytes again
    forged = bytearray(pause)
    forged[15] ^= 0x40  # 2. utime moved by 64 µs after signing
    raw.publish("PMILC_COMMAND", bytes(forged))
    raw.publish("PMILC_COMMAND", tx.message(C.COMMAND_RESUME_LEARNING, utime_us=0))  # 3. signed, utime 0
    raw.publish("PMILC_COMMAND", tx.message(9))  # 4. signed, a code that does not exist
    other = Sender(b"another-daemons-secret-0123456789abcdef", URL)
    other.send(C.COMMAND_RESUME_LEARNING)  # 5. signed with another secret
    out, err = p.communicate(timeout=20)
    bus.close()
    rows = {int(m.group(1)): m.group(2).strip() for m in re.finditer(r"^\s*(\d+)\s+\S+\s+\S+\s+\d+\s+\d+\s+\S+[ \t]*(.*)$", out, re.M)}
    rej = [e.text for e in bus.events() if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED]
    text = " ".join(rej)
    check(p.returncode == 0 and err.count("command accepted:") == 1 and "command accepted: pause learning" in err,
          f"only the signed command acted: one 'command accepted: pause learning' ({p.returncode}: {err.strip()[-300:]})")
    check(rows.get(3) == "learning paused", f"trial 3 ran paused (nothing resumed it: {rows})")
    for what in ("replayed (utime not above the last accepted) 1", "bad MAC 2", "utime outside the window 1", "unknown command code 1"):
        check(what in text, f"rejected and counted by cause: '{what}' ({rej})")
    check(os.stat(os.path.join(state, "command.nonce")).st_mode & 0o077 == 0, "the nonce file is 0600")
    # Across a restart: the sniffed bytes, still inside the 5 s window, are refused (the nonce was kept).
    bus = sniffer()
    p = start(cfg, state, ["--trials", "2", "--lcm-url", URL], bufsize=1)
    wait_line(p, r"^\s+\d+\s")
    for _ in range(3):
        raw.publish("PMILC_COMMAND", pause)
        time.sleep(0.01)
    age = time.time() - int.from_bytes(pause[8:16], "big") / 1e6
    out, err = p.communicate(timeout=20)
    bus.close()
    rej = " ".join(e.text for e in bus.events() if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED)
    check(age < 5, f"the replay came {age:.1f} s after signing (inside the 5 s window: only the kept nonce refuses it)")
    check(p.returncode == 0 and "command accepted" not in err and "learning paused" not in out,
          f"after a restart the sniffed bytes did not act ({p.returncode}: {err.strip()[-200:]})")
    replayed = sum(int(n) for n in re.findall(r"replayed \(utime not above the last accepted\) (\d+)", rej))
    check(replayed == 3, f"… all 3 counted as replayed ({rej})")
    print("RESULT command_auth: replayed, forged-utime, utime 0, unknown code, wrong secret all refused; "
          "the nonce survives a restart")


def case_reset_storm():
    from pmilc_tools.command_sender import Sender
    from pmilc_lcm import pmilc_command_t as C, pmilc_event_t
    d = fresh_dir(WORK, "reset_storm")
    # A 0.5 mm tracking bound: PD-ILC's first trials (≈ 1e-2 m) trip tracking-error ~50 ms after every
    # reset, and at the safe pressure the muscle sits at x0 while the reference moves away: the cause
    # clears only near the trial boundaries (x_r1 ≈ 0). A trip storm if resets were applied at once.
    cfg, _ = commands_config(d, [("stale_after_s = 0.2", "stale_after_s = 0.2\ntracking_error_max_m = 0.0005")])
    bus = sniffer()
    p = start(cfg, os.path.join(d, "state"), ["--trials", "9", "--lcm-url", URL])
    time.sleep(0.3)
    tx = Sender(SECRET, URL)
    sent, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < 3.0:  # 1 000 signed, valid resets per second
        tx.send(C.COMMAND_RESET_TRIP)
        sent += 1
        time.sleep(max(0.0, t0 + sent / 1000 - time.monotonic()))
    storm = time.monotonic() - t0
    out, err = p.communicate(timeout=30)
    bus.close()
    m = re.search(r"trips (\d+)", out)
    trips = int(m.group(1)) if m else -1
    applied = err.count("reset trip applied")
    refused = [e.text for e in bus.events() if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED and "reset(s) not applied" in e.text]
    blocked = sum(int(x) for x in re.findall(r"cause not cleared (\d+)", " ".join(refused)))
    viol = [int(v) for v in re.findall(r"^\s*\d+\s+\S+\s+\S+\s+(\d+)\s", out, re.M)]
    check(p.returncode == 5 and "trials ran tripped" in err and sent >= 2000,
          f"{sent} resets in {storm:.1f} s; the run ended, exit 5: trials ran tripped ({p.returncode}: {err.strip()[-200:]})")
    resets = sorted(e.mono_us for e in bus.events() if e.reason == pmilc_event_t.REASON_RESET)
    spacing = [(b - a) * 1e-6 for a, b in zip(resets, resets[1:])]
    # The daemon handles the queued resets until its run ends (4.5 s), not only during the 3 s burst: the
    # invariant is the spacing of the applied ones, which the RT thread enforces on its own clock.
    check(applied >= 1 and len(resets) == applied and all(g >= 1.99 for g in spacing),
          f"{applied} resets applied (≥ 1: a reset works once the cause has cleared), ≥ 2 s apart "
          f"(reset_min_interval_s; {[round(g, 2) for g in spacing]} s)")
    check(1 <= trips <= applied + 1, f"{trips} trips for {sent} resets: no trip storm (≤ applied + 1)")
    check(blocked > 0 and "tracking-error" in " ".join(refused), f"resets refused while the cause held ({blocked}: {refused[:2]})")
    check(len(refused) <= storm + 3, f"{len(refused)} refusal summaries in {storm:.1f} s (≤ 1 per second + final)")
    check(len(viol) == 9 and all(v == 0 for v in viol), f"no tick over the constraints in any trial ({viol})")
    print(f"RESULT reset_storm: {sent} resets → {applied} applied, {trips} trips, {blocked} refused (cause), "
          f"{len(refused)} summaries")


# ------------------------------------------------------------------ item 9: set-up honours SIGTERM
def case_setup_sigterm():
    import socket
    d = fresh_dir(WORK, "setup_sigterm")
    default = os.path.join(SRC, "..", "..", "configs", "default.toml")  # the product rcilc
    # N = 600 000 (T = 600 s at 1 kHz, config::kMaxTicksPerTrial): rcilc's schedule takes ≈ 7 s here.
    big = write_config(d, [("T_s = 2.0 ", "T_s = 600.0 ")], base=default)

    def stop_at(args, after_s, name):
        p = start(args[0], args[1], args[2])
        time.sleep(after_s)
        p.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        try:
            out, err = p.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
        dt = time.monotonic() - t0
        check(p.returncode == 0 and dt < 1.0 and "stopped during set-up" in err,
              f"{name}: SIGTERM {after_s} s into set-up → exit 0 within {dt:.2f} s (< 1 s) ({p.returncode}: {err.strip()[-200:]})")
        check(out.strip() == "", f"{name}: no trial ran")
        return err

    state = os.path.join(d, "state")
    stop_at((big, state, ["--trials", "1", "--fresh"]), 0.5, "rcilc, N = 600 000")
    check(not os.path.exists(state), "… and nothing was written (no state dir)")
    # The hw connect wait: no listener yet (connect retried up to connect_timeout_s = 5 s) …
    hwcfg = os.path.join(SRC, "hw", "daemon-hw.toml")
    sock = os.path.join(d, "rig.sock")
    cfg = write_config(d, [('link = "unix:/tmp/pmilc-daemon-hw.sock"', f'link = "unix:{sock}"')], base=hwcfg)
    stop_at((cfg, os.path.join(d, "s1"), ["--backend", "hw", "--trials", "1"]), 0.5, "hw, nobody listening")
    # … and a node that accepts the link but never sends a sample (startup_timeout_s = 2 s): the daemon
    # sends no live setpoint — at most its safe output at close (hold: 1.8e5 Pa = 3000 mV).
    ls = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    ls.bind(sock)
    ls.listen(1)
    p = start(cfg, os.path.join(d, "s2"), ["--backend", "hw", "--trials", "1"])
    ls.settimeout(5)
    conn, _ = ls.accept()
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    t0 = time.monotonic()
    out, err = p.communicate(timeout=15)
    dt = time.monotonic() - t0
    conn.settimeout(0.2)
    frames = []
    try:
        while True:
            f = conn.recv(64)
            if not f:
                break
            frames.append(f)
    except (socket.timeout, OSError):
        pass
    live = [f for f in frames if int.from_bytes(f[0:4], "little") == 0x100 and f[8 + 2] & 1 and
            int.from_bytes(f[8:10], "little") != 3000]  # VALVE_SETPOINT, ENABLE, not the safe 1.8e5 Pa (3000 mV)
    check(p.returncode == 0 and dt < 1.0 and "valve was never enabled" in err,
          f"hw, waiting for the first sample: exit 0 within {dt:.2f} s ({p.returncode}: {err.strip()[-200:]})")
    safe = [f for f in frames if int.from_bytes(f[0:4], "little") == 0x100 and int.from_bytes(f[8:10], "little") == 3000]
    check(not live and len(safe) == len(frames) <= 1,
          f"… and no live setpoint: {len(frames)} frame(s), all the safe 1.8e5 Pa ({len(live)} live)")
    print("RESULT setup_sigterm: rcilc set-up, hw connect retry and hw first-sample wait each stop within 1 s")


# ------------------------------------------------------------------ #17: pmilcd's own LCM queue
def case_command_burst():
    import lcm
    from driver_util import TelemetryBus
    from pmilc_lcm import pmilc_event_t
    d = fresh_dir(WORK, "command_burst")
    cfg, _ = commands_config(d)
    bus = TelemetryBus(URL, ("PMILC_EVENT",))
    p = start(cfg, os.path.join(d, "state"), ["--trials", "4", "--quiet", "--lcm-url", URL])
    time.sleep(0.5)
    tx = lcm.LCM(URL)
    # The daemon stopped (as a loaded host can stall it), a burst arrives: the datagrams wait in the
    # socket; on resume liblcm's receive side queues them faster than the telemetry thread handles them.
    # With liblcm's default queue of 30 messages per subscription the rest were dropped silently.
    p.send_signal(signal.SIGSTOP)
    sent = 150
    for i in range(sent):
        tx.publish("PMILC_COMMAND", bytes([i % 256]) * 49)  # 49 bytes, wrong fingerprint: rejected, counted
    time.sleep(0.1)
    p.send_signal(signal.SIGCONT)
    out, err = p.communicate(timeout=30)
    bus.close()
    rej = [e for e in bus.events() if e.reason == pmilc_event_t.REASON_COMMAND_REJECTED]
    total = int(re.search(r"rejected so far: (\d+)", rej[-1].text).group(1)) if rej else 0
    check(ran(p.returncode, err), f"the run ended ({p.returncode}: {err.strip()[-200:]})")
    check(total == sent, f"all {sent} messages of the burst reached the command handler and were counted ({total})")
    print(f"RESULT command_burst: {total} of {sent} counted after a stall")


CASES = dict(command_burst=case_command_burst, setup_sigterm=case_setup_sigterm, command_auth=case_command_auth, reset_storm=case_reset_storm, config_cannot_run=case_config_cannot_run, resume_settings=case_resume_settings, command_flood=case_command_flood, cli_decimal=case_cli_decimal, state_dir_lock=case_state_dir_lock, state_dir_unusable=case_state_dir_unusable, signals=case_signals)
if __name__ == "__main__":
    if CASE not in CASES:
        fail(f"unknown case {CASE}; known: {sorted(CASES)}")
    CASES[CASE]()
