"""The emulator link (issue 19 item 15) through the real processes: pmilc-rig ↔ pmilcd --backend hw.

usage: daemon_hw_link.py CASE PMILCD PYTHON CONFIG WORK
Re-executes itself in a private network namespace (`unshare -n`; exit 77 where refused).
  socket_owner  a second pmilc-rig on a taken socket path: exit 2 within 2 s, one line naming the first
                one's PID; the first one's socket is untouched (same inode) and still serves a host. A
                socket another program put at the path after the first one bound it survives the first
                one's exit (it unlinked the socket of whoever held the path). A SIGKILLed rig's stale
                socket is taken over by the next one (the lock died with it).
  relink        SIGKILL of the emulator in trial 2: the daemon trips and holds the safe pressure; a new
                emulator on the same path: the daemon reconnects with back-off (stderr says when), the trip
                stays latched — a signed RESET_TRIP before the link is back is refused (sensor-stale /
                sensor-fault), one after it is applied — later trials run clean and learn; exit 5 with
                "N of M trials ran tripped".
  lcm_stall     (issue 17) link = lcm, the daemon stopped 0.15 s: the SENSOR messages that piled up all reach the
                backend (liblcm's default queue of 30 per subscription dropped ≈ 120 of them silently)
  sigstop       (item 10) SIGSTOP of the daemon for 2 s in trial 2, then SIGCONT: the frames the node sent
                meanwhile are dropped (older than max_sample_age_s: frames_too_old), none becomes a sample, no
                velocity spike, and no trial counts a tick over the constraints (the stop trips sensor-stale).
"""
import os
import re
import signal
import socket
import subprocess
import sys
import time

CASE, PMILCD, PY, CONFIG, WORK = sys.argv[1:6]
URL = "udpm://239.255.76.67:7667?ttl=0"  # only ever inside the test's network namespace
if os.environ.get("PMILC_HWL_NS") != "1":
    if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        print("SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)")
        sys.exit(77)
    os.execvpe("unshare", ["unshare", "-n", sys.executable] + sys.argv, dict(os.environ, PMILC_HWL_NS="1"))
for cmd in ("ip link set lo up", "ip link set lo multicast on", "ip route add 224.0.0.0/4 dev lo"):
    subprocess.run(cmd.split(), check=True)
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, ".."))
sys.path.insert(0, HERE)
from driver_util import TelemetryBus, check  # noqa: E402
from hw_case_common import prepare, rt_prefix  # noqa: E402

ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\d+)\s+(\d+)\s+(\S+)(.*)$")
SECRET = b"hw-link-test-secret-0123456789abcdef"


def rig(sock, extra=()):
    return subprocess.Popen(rt_prefix(70) + [PY, "-m", "pmilc_tools.rig_emulator", "--rate-hz", "1000", "--duration", "60",
                                             "--can", f"pmilc_unix:{sock}"] + list(extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_path(p, timeout=10):
    deadline = time.monotonic() + timeout
    while not os.path.exists(p) and time.monotonic() < deadline:
        time.sleep(0.01)
    check(os.path.exists(p), f"{p} appeared")


def case_socket_owner():
    cfg, sock = prepare(CONFIG, WORK, "unix")
    a = rig(sock)
    wait_path(sock)
    ino = os.stat(sock).st_ino
    t0 = time.monotonic()
    b = rig(sock)
    try:
        out, err = b.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        b.kill()
        out, err = b.communicate()
        check(False, "second pmilc-rig on the same path: still running after 10 s (it took the path over)")
    lines = err.strip().splitlines()
    check(b.returncode == 2 and time.monotonic() - t0 < 5, f"second pmilc-rig on the same path: exit 2 ({b.returncode})")
    check(len(lines) == 1 and "in use" in lines[0] and f"PID {a.pid}" in lines[0], f"one line naming PID {a.pid}: {lines}")
    check(os.stat(sock).st_ino == ino and a.poll() is None, "the first one's socket is untouched, it still runs")
    d = subprocess.run([PMILCD, "--config", cfg, "--backend", "hw", "--trials", "1", "--quiet", "--state-dir",
                        os.path.join(WORK, "state")], capture_output=True, text=True, timeout=30)
    check(d.returncode in (0, 5) and "stopped after 1 trials" in d.stdout, f"a host still reaches the first one ({d.returncode}: {d.stderr.strip()[-200:]})")
    # Another program replaces the socket at the path; the first rig's exit must leave it alone.
    os.unlink(sock)
    other = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
    other.bind(sock)
    theirs = os.stat(sock).st_ino
    a.send_signal(signal.SIGTERM)
    a.communicate(timeout=10)
    check(os.path.exists(sock) and os.stat(sock).st_ino == theirs, "the first rig's exit did not delete another's socket")
    other.close()
    os.unlink(sock)
    # A SIGKILLed rig leaves its socket file; its lock dies with it: the next rig takes the path.
    k = rig(sock)
    wait_path(sock)
    k.kill()
    k.communicate()
    check(os.path.exists(sock), "a SIGKILLed rig's socket file stays behind")
    n = rig(sock)
    time.sleep(1.0)
    check(n.poll() is None, f"the next rig takes over the stale path (running: {n.poll()})")
    n.send_signal(signal.SIGTERM)
    n.communicate(timeout=10)
    check(not os.path.exists(sock), "its own socket removed at its exit")
    print("RESULT socket_owner: second rig refused naming the holder; another's socket survives; stale path taken over")


def case_relink():
    sys.path.insert(0, os.path.join(HERE, "..", "..", "..", "python"))
    from pmilc_tools.command_sender import Sender
    from pmilc_lcm import pmilc_command_t as C, pmilc_event_t
    tok = os.path.join(WORK, "..", os.path.basename(WORK) + ".secret")
    cfg, sock = prepare(CONFIG, WORK, "unix", edits=[
        (r"^# token_file = .*$", f'token_file = "{tok}"'),  # reset_min_interval_s 2 s: the first reset is free
        (r"^enabled = false .*$", "enabled = true")])
    if os.path.exists(tok):
        os.unlink(tok)
    fd = os.open(tok, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.write(fd, SECRET)
    os.close(fd)
    bus = TelemetryBus(URL, ("PMILC_EVENT", "PMILC_STATE"))
    a = rig(sock)
    wait_path(sock)
    d = subprocess.Popen(rt_prefix(60) + [PMILCD, "--config", cfg, "--backend", "hw", "--trials", "8", "--lcm-url", URL,
                                          "--state-dir", os.path.join(WORK, "state")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)
    rows = []
    while len(rows) < 1:  # trial 1 done: kill the node in trial 2
        line = d.stdout.readline()
        check(line != "", "the daemon runs trial 1")
        if ROW.match(line):
            rows.append(line)
    time.sleep(0.2)
    a.kill()
    a.communicate()
    killed = time.monotonic()
    tx = Sender(SECRET, URL)
    time.sleep(0.5)
    tx.send(C.COMMAND_RESET_TRIP)  # the link is down: the cause has not cleared
    time.sleep(0.3)
    b = rig(sock)  # a new node on the same path (the killed one's stale socket is taken over)
    applied_at = None
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and applied_at is None:  # one reset per 0.6 s until one is applied
        time.sleep(0.6)
        tx.send(C.COMMAND_RESET_TRIP)
        if any(b"reset trip applied" in e for e in list(bus.raw["PMILC_EVENT"])):
            applied_at = time.monotonic()
    out, err = d.communicate(timeout=60)
    b.send_signal(signal.SIGTERM)
    b.communicate(timeout=10)
    bus.close()
    ev = bus.events()
    trips = [e for e in ev if e.severity == pmilc_event_t.SEVERITY_TRIP]
    table = {int(m.group(1)): m.group(7).strip() for m in (ROW.match(x) for x in (rows + out.splitlines())) if m}
    refused = " ".join(e.text for e in ev if "reset(s) not applied" in e.text)
    m = re.search(r"reconnected after (\S+) s", err)
    check(trips and trips[0].reason in (pmilc_event_t.REASON_SENSOR_STALE, pmilc_event_t.REASON_SENSOR_FAULT),
          f"the link loss tripped sensor-stale/-fault ({[(e.reason, e.trial) for e in trips]})")
    check("went down; reconnecting" in err and m is not None, f"the daemon reconnected ({err.strip()[-400:]})")
    check(re.search(r"cause not cleared [1-9]\d* \(sensor-(stale|fault)\)", refused) is not None,
          f"a reset while the link was down was refused ({refused})")
    check(applied_at is not None, f"a reset after the reconnect was applied ({killed:.1f})")
    clean = [t for t, note in table.items() if note == "" and t > trips[0].trial]
    check(sorted(table) == list(range(1, 9)) and clean and max(clean) == 8,
          f"8 trials; after the reset the trials run clean and learn ({table})")
    check(d.returncode == 5 and re.search(r"\d+ of 8 trials ran tripped", err) is not None,
          f"exit 5, naming the tripped trials ({d.returncode}: {err.strip()[-200:]})")
    print(f"RESULT relink: reconnected after {m.group(1)} s; reset refused while down, applied after; "
          f"clean trials {clean}; exit 5")


def case_sigstop():
    from pmilc_lcm import pmilc_state_t
    cfg, sock = prepare(CONFIG, WORK, "unix")
    bus = TelemetryBus(URL, ("PMILC_STATE", "PMILC_TRIAL"))
    a = rig(sock)
    wait_path(sock)
    d = subprocess.Popen([PMILCD, "--config", cfg, "--backend", "hw", "--trials", "5", "--lcm-url", URL,
                          "--state-dir", os.path.join(WORK, "state")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, bufsize=1)
    first = ""
    while not ROW.match(first):  # trial 1 done; stop the daemon in trial 2
        first = d.stdout.readline()
        check(first != "", "the daemon runs trial 1")
    time.sleep(0.2)
    d.send_signal(signal.SIGSTOP)
    stopped = time.monotonic()
    time.sleep(2.0)  # the node goes on sending: its frames wait in the socket (or it blocks on a full one)
    d.send_signal(signal.SIGCONT)
    out, err = d.communicate(timeout=60)
    a.send_signal(signal.SIGTERM)
    a.communicate(timeout=10)
    bus.close()
    states = bus.states()
    table = [ROW.match(x) for x in [first] + out.splitlines()]
    viol = [int(m.group(4)) for m in table if m]
    m = re.search(r"frames_too_old=(\d+)", err)
    # Where the daemon stood still: the first tick after the 2 s hole in its wake-ups.
    gap_at = next((i for i in range(1, len(states)) if states[i].wake_mono_us - states[i - 1].wake_mono_us > 1.5e6), None)
    check(gap_at is not None, f"the telemetry shows the 2 s stop ({len(states)} states)")
    after = states[gap_at:gap_at + 400]
    new = [s for p, s in zip(states[gap_at - 1:], after) if s.sample_sequence != p.sample_sequence]
    used_old = [s.sample_age_ns for s in new if s.sample_age_ns > 0.1e9]
    check(not used_old, f"no frame received during the stop became a sample (ages {[a * 1e-9 for a in used_old[:5]]} s)")
    check(all(abs(s.x2) < 0.17 for s in after), f"no estimated velocity spike after the resume (max |x2| "
                                               f"{max(abs(s.x2) for s in after):.3f} m/s)")
    check(len(viol) == 5 and all(v == 0 for v in viol), f"no tick counted over the constraints in any trial ({viol})")
    check(m is not None and int(m.group(1)) > 0, f"frames older than max_sample_age_s were dropped ({m.group(0) if m else err[-300:]})")
    check(d.returncode == 5, f"the stop tripped its trial (sensor-stale), exit 5 ({d.returncode}: {err.strip()[-200:]})")
    print(f"RESULT sigstop: {m.group(1)} stale frames dropped, 0 used; violations {viol}")


def case_lcm_stall():
    from hw_case_common import start_emulator, stop_emulator
    cfg, _ = prepare(CONFIG, WORK, "lcm", edits=[(r"^max_sample_age_s = .*$", "max_sample_age_s = 1.0"),
                                                  (r"^stale_after_s = .*$", "stale_after_s = 1.0")])
    emu = start_emulator(PY, "lcm", None, URL)
    d = subprocess.Popen([PMILCD, "--config", cfg, "--backend", "hw", "--trials", "3", "--quiet", "--lcm-url", URL,
                          "--state-dir", os.path.join(WORK, "state")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)  # inside trial 2
    d.send_signal(signal.SIGSTOP)
    time.sleep(0.15)  # ≈ 150 SENSOR messages wait in the socket (≈ 120 KB of its 208 KB)
    d.send_signal(signal.SIGCONT)
    out, err = d.communicate(timeout=60)
    stop_emulator(emu, "lcm")
    m = re.search(r"^pmilcd: hw link: (.*)$", err, flags=re.M)
    c = {k: int(v) for k, v in (kv.split("=") for kv in m.group(1).split())} if m else {}
    # With liblcm's default queue of 30 messages per subscription ≈ 120 of them were dropped silently
    # (counted by the backend only as a SEQ gap); with kLcmQueueCapacity all reach it (1 s stale bounds
    # here, so that none is judged too old either).
    check(bool(c) and c.get("frames_missed", -1) <= 5, f"a 0.15 s stall loses no SENSOR message: frames_missed "
                                                      f"{c.get('frames_missed')} (≤ 5), samples {c.get('samples')}")
    print(f"RESULT lcm_stall: frames_missed {c.get('frames_missed')}, samples {c.get('samples')}")


{"socket_owner": case_socket_owner, "relink": case_relink, "sigstop": case_sigstop, "lcm_stall": case_lcm_stall}[CASE]()
