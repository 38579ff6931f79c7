"""Security rows of issue 7 through the real pmilcd (one ctest test per CASE; docs/safety.md §1).

usage: security_cases.py CASE PMILCD PYDIR SRCDIR WORK
SRCDIR is test/integration. Every case re-executes itself in a private network namespace
(`unshare -n`, loopback multicast only, udpm://239.255.76.67:7667?ttl=0) and exits 77
(skip) where the namespace or a privilege change is refused.
  ttl_default     the daemon's packets carry IP TTL 0 and never leave through a device
  commands_off    PMILC_COMMAND is ignored with [commands] off; acts when on (control)
  nonroot         runs as nobody; --realtime refused without caps (exit 3, one line,
                  nothing written); with CAP_SYS_NICE + CAP_IPC_LOCK only: SCHED_FIFO
  state_modes     state dir 0700, file 0600 under umask 000
  state_symlinks  symlinked state dir / state file: refused at start (exit 2, one line), target untouched
  service_unit    docs/pmilcd.service: systemd-analyze verify + the hardening keys
"""
import ctypes
import glob
import hashlib
import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
import tomllib

CASE, PMILCD, PYDIR, SRC, WORK = [sys.argv[1]] + [os.path.abspath(a) for a in sys.argv[2:6]]
REPO = os.path.abspath(os.path.join(SRC, "..", ".."))
URL = "udpm://239.255.76.67:7667?ttl=0"
GROUP, PORT = "239.255.76.67", 7667
SHORT = os.path.join(SRC, "short-trial.toml")      # T = 0.5 s
DEFAULT = os.path.join(REPO, "configs", "default.toml")  # T = 2 s
NOBODY = 65534

if CASE != "service_unit" and os.environ.get("PMILC_SECURITY_NS") != "1":
    if subprocess.run(["unshare", "-n", "true"], capture_output=True).returncode != 0:
        print("SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)")
        sys.exit(77)
    os.execvpe("unshare", ["unshare", "-n", sys.executable] + sys.argv, dict(os.environ, PMILC_SECURITY_NS="1"))
if CASE != "service_unit":
    for cmd in ("ip link set lo up", "ip link set lo multicast on", "ip route add 224.0.0.0/4 dev lo"):
        subprocess.run(cmd.split(), check=True)
sys.path.insert(0, PYDIR)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "python"))  # pmilc_tools
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import driver_util  # noqa: E402
from driver_util import TelemetryBus, check, fail, fresh_dir, skip  # noqa: E402,F401
import lcm  # noqa: E402
from pmilc_lcm import pmilc_command_t, pmilc_event_t  # noqa: E402



def asan_build(binary):
    """True when binary carries the AddressSanitizer runtime (the make test ASan pass): GCC links
    libasan.so, clang links it statically; both leave __asan_init in the binary."""
    try:
        with open(binary, "rb") as f:
            return b"__asan_init" in f.read()
    except OSError:
        return False

def workdir(name):
    return fresh_dir(WORK, name)


def write_config(d, edits=(), base=SHORT):
    return driver_util.write_config(d, base, edits)


def daemon(cfg, state, extra=(), wrap=(), **kw):
    return subprocess.Popen(list(wrap) + [PMILCD, "--config", cfg, "--state-dir", state] + list(extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def finish(p, timeout=40):
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        fail(f"pmilcd did not finish within {timeout} s")
    return out, err


def Bus():
    return TelemetryBus(URL, ("PMILC_EVENT", "PMILC_BUFFERS"))


# ------------------------------------------------------------------ 1. ttl=0
def capture(stop):
    """Every IPv4 UDP datagram to GROUP:PORT seen on any interface: [(ifname, ttl)] (first
    fragments only: a large LCM message is IP-fragmented on a 1500 B link)."""
    s = socket.socket(socket.AF_PACKET, socket.SOCK_DGRAM, socket.htons(0x0003))  # ETH_P_ALL
    s.settimeout(0.05)
    seen = []

    def run():
        while not stop.is_set():
            try:
                data, addr = s.recvfrom(65535)
            except socket.timeout:
                continue
            ihl = (data[0] & 0x0F) * 4
            first = int.from_bytes(data[6:8], "big") & 0x1FFF == 0
            if (addr[1] == 0x0800 and data[9] == 17 and first and socket.inet_ntoa(data[16:20]) == GROUP
                    and int.from_bytes(data[ihl + 2:ihl + 4], "big") == PORT):
                seen.append((addr[0], data[8]))
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return seen, t


IP_RECVTTL = 12  # linux/in.h (Python's socket module lacks it); the cmsg type is IP_TTL


def receiver(stop):
    """A local member of GROUP:PORT (as lcm-spy would be) that reads each datagram's IP TTL
    from its header (IP_RECVTTL): [ttl]."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("", PORT))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, socket.inet_aton(GROUP) + socket.inet_aton("0.0.0.0"))
    s.setsockopt(socket.IPPROTO_IP, IP_RECVTTL, 1)
    s.settimeout(0.05)
    ttls = []

    def run():
        while not stop.is_set():
            try:
                _, anc, _, _ = s.recvmsg(65535, socket.CMSG_SPACE(4))
            except socket.timeout:
                continue
            ttls.extend(int.from_bytes(d[:4], sys.byteorder) for lvl, typ, d in anc
                        if lvl == socket.IPPROTO_IP and typ == socket.IP_TTL)
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return ttls, t


def socket_ttls(pid):
    """IP_MULTICAST_TTL of each AF_INET UDP socket of the process, read with getsockopt on a
    duplicate fd (pidfd_getfd, Linux >= 5.6): the kernel's own setting, not a parsed URL."""
    libc = ctypes.CDLL(None, use_errno=True)
    pidfd = os.pidfd_open(pid)
    ttls = []
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                if not os.readlink(f"/proc/{pid}/fd/{fd}").startswith("socket:"):
                    continue
            except OSError:
                continue
            dup = libc.syscall(438, pidfd, int(fd), 0)  # SYS_pidfd_getfd (x86-64 and arm64)
            if dup < 0:
                e = ctypes.get_errno()
                if e in (1, 38):  # EPERM, ENOSYS: the kernel or a security module forbids it
                    skip(f"pidfd_getfd refused: {os.strerror(e)}")
                continue  # EBADF: the fd closed meanwhile
            s = socket.socket(fileno=dup)
            if s.family == socket.AF_INET and s.type == socket.SOCK_DGRAM:
                ttls.append(s.getsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL))
            s.close()
    finally:
        os.close(pidfd)
    return ttls


def ttl_run(name, cfg, extra=()):
    d = workdir(name)
    stop = threading.Event()
    seen, t = capture(stop)
    local, t2 = receiver(stop)
    p = daemon(cfg, os.path.join(d, "state"), ["--trials", "1", "--quiet"] + list(extra))
    ttls = sample_while_running(p, lambda: socket_ttls(p.pid) or None, timeout=5) or []
    out, err = finish(p)
    time.sleep(0.2)
    stop.set()
    t.join()
    t2.join()
    # Exit 0, or 5 when the one trial ran tripped (a host stall past the stale window, named on stderr: seen under
    # stress-ng, "sample age at the trip 25.7 ms"): a tripped trial still publishes every tick, and what this case
    # judges is the TTL of those datagrams, not the host's scheduling (the datagram count is checked below).
    tripped = p.returncode == 5 and "ran tripped" in err
    check(p.returncode == 0 or tripped, f"{name}: exit 0, or 5 with the trip named ({p.returncode}: {err.strip()[-200:]})")
    wire = [ttl for ifname, ttl in seen if ifname == "veth1"]
    print(f"{name}: captured (interface, TTL): " + str({k: seen.count(k) for k in sorted(set(seen))}) +
          f"; local member received {len(local)} with TTLs {sorted(set(local))}")
    return local, wire, ttls


def case_ttl_default():
    # (a) Every shipped config that names a udpm URL asks for ttl=0.
    urls = {}
    for f in sorted(glob.glob(os.path.join(REPO, "configs", "*.toml"))):
        def walk(t, where):
            for k, v in t.items():
                if isinstance(v, dict):
                    walk(v, where + [k])
                elif isinstance(v, str) and v.startswith("udpm://"):
                    urls[f"{os.path.basename(f)}:{'.'.join(where + [k])}"] = v
        walk(tomllib.load(open(f, "rb")), [])
    check("default.toml:telemetry.url" in urls, f"default.toml has a udpm telemetry.url ({urls})")
    bad = {k: v for k, v in urls.items() if not re.search(r"[?&]ttl=0(&|$)", v)}
    check(not bad, f"{len(urls)} udpm URLs in configs/*.toml, all ttl=0 (not: {bad})")
    # (b) A wire: the multicast route goes out through veth0, whose far end veth1 is "the
    # network" (same namespace, so one capture sees both). A datagram that veth1 receives
    # has left the sending stack through a device; TTL 0 multicast is looped back to local
    # sockets and dropped before any device (ip_mc_output). Control: ttl=1 crosses the wire.
    setup = ["ip link add veth0 type veth peer name veth1", "ip link set veth0 up", "ip link set veth1 up",
             "ip addr add 10.99.0.1/24 dev veth0", "ip addr add 10.99.0.2/24 dev veth1",
             "ip route replace 224.0.0.0/4 dev veth0"]
    for cmd in setup:
        if subprocess.run(cmd.split(), capture_output=True).returncode != 0:
            skip(f"cannot build the veth wire ({cmd})")
    # The daemon with the shipped default (no --lcm-url), and with no telemetry.url at all
    # (the compiled-in default).
    no_url = write_config(workdir("ttl_no_url_cfg"), [('url = "udpm://239.255.76.67:7667?ttl=0"', "")], base=DEFAULT)
    for name, cfg in (("ttl_default", DEFAULT), ("ttl_builtin", no_url)):
        local, wire, ttls = ttl_run(name, cfg)
        check(len(local) >= 1000, f"{name}: a local member received {len(local)} datagrams (>= 1000: 1 trial at 1 kHz)")
        check(set(local) == {0}, f"{name}: every one has IP TTL 0 in its header ({sorted(set(local))})")
        check(not wire, f"{name}: none arrived at the far end of the wire ({len(wire)})")
        check(ttls and set(ttls) == {0}, f"{name}: getsockopt(IP_MULTICAST_TTL) of the daemon's UDP sockets = {ttls}")
    local, wire, ttls = ttl_run("ttl_control", DEFAULT, ["--lcm-url", "udpm://239.255.76.67:7667?ttl=1"])
    check(len(wire) >= 1000 and set(wire) == {1} and set(ttls) == {1} and set(local) == {1},
          f"control ttl=1: {len(wire)} datagrams crossed the wire with TTL {sorted(set(wire))}, socket TTL {ttls} "
          "(the wire and the capture can show a leak)")
    print(f"RESULT ttl_default: {len(urls)} config URLs ttl=0; default + built-in URL: TTL 0, 0 datagrams on the wire "
          f"(ttl=1 control: {len(wire)})")


# ------------------------------------------------------------------ 2. commands off
def udp_ports(pid):
    """Local ports of the process's bound UDP sockets (from /proc/net/udp by inode)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            m = re.match(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if m:
            inodes.add(m.group(1))
    ports = []
    for line in open("/proc/net/udp").read().splitlines()[1:]:
        f = line.split()
        if f[9] in inodes:
            ports.append(int(f[1].split(":")[1], 16))
    return ports


def command_run(name, enabled):
    d = workdir(name)
    token = "s3cret-key-of-the-security-test-0123456789"
    tok = os.path.join(d, "command.token")
    fd = os.open(tok, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.write(fd, token.encode())
    os.close(fd)
    edits = [('# token_file = "/etc/pmilc/command.token"', f'token_file = "{tok}"')]
    if enabled:
        edits.append(("enabled = false             # off by default", "enabled = true  # on: positive control"))
    cfg = write_config(d, edits)
    bus = Bus()
    from pmilc_tools.command_sender import Sender
    tx = Sender(token.encode(), URL)
    p = daemon(cfg, os.path.join(d, "state"), ["--trials", "4", "--lcm-url", URL], bufsize=1)
    rows = {}
    deadline, sent = time.monotonic() + 20, False
    while time.monotonic() < deadline:
        m = re.match(r"^\s*(\d+)\s+\S+\s+\S+\s+\d+\s+\d+\s+\S+\s*(.*)$", p.stdout.readline())
        if m:
            rows[int(m.group(1))] = m.group(2).strip()
            if int(m.group(1)) == 1 and not sent:  # trial 2 runs: pause learning from now on
                ports = udp_ports(p.pid)
                for _ in range(3):  # three, each signed (a copy is a replay): loopback UDP could lose one
                    tx.send(pmilc_command_t.COMMAND_PAUSE_LEARNING)
                    time.sleep(0.01)
                sent = True
            if int(m.group(1)) == 4:
                break
    out, err = finish(p)
    bus.close()
    check(sent and p.returncode == 0, f"{name}: command sent during trial 2; exit 0 ({p.returncode}: {err.strip()[-200:]})")
    return rows, ports, err, bus.events(), bus.buffers()


def case_commands_off():
    # Off (the default [commands]): a well-formed PAUSE_LEARNING with a token in the right
    # format (the token file exists, 0600) must change nothing: trials 3 and 4 still learn.
    rows, ports, err, ev, bufs = command_run("commands_off", enabled=False)
    check(PORT not in ports, f"off: the daemon has no socket bound to {PORT} (does not subscribe; bound UDP ports {ports})")
    check(all(rows.get(t) == "" for t in (1, 2, 3, 4)), f"off: no trial 'learning paused' ({rows})")
    check(all(rows_differ(bufs, t) for t in (3, 4, 5)), "off: trials 2..4 were learned (each PMILC_BUFFERS differs from the one before)")
    cmd_ev = [e.text for e in ev if "command" in e.text or e.reason in (pmilc_event_t.REASON_COMMAND_REJECTED, pmilc_event_t.REASON_RESET)]
    check(not cmd_ev and not re.search(r"command (accepted|rejected)", err), f"off: no command event, nothing counted, no stderr line ({cmd_ev})")
    # On (control): the same message with the right token pauses learning.
    rows, ports, err, ev, bufs = command_run("commands_on", enabled=True)
    check(PORT in ports, f"on: the daemon has a socket bound to {PORT} ({ports})")
    check("command accepted: pause learning" in err, "on: 'command accepted: pause learning' on stderr")
    check(rows.get(3) == "learning paused" and rows.get(4) == "learning paused", f"on: trials 3 and 4 'learning paused' ({rows})")
    check(not rows_differ(bufs, 5), "on: trial 4 was not learned (PMILC_BUFFERS 5 == 4)")
    print(f"RESULT commands_off: off = not subscribed, learning unaffected, nothing counted; on = paused ({rows})")


def rows_differ(bufs, t):
    return t in bufs and t - 1 in bufs and bufs[t].data != bufs[t - 1].data


# ------------------------------------------------------------------ 3. no root
CAP_IPC_LOCK, CAP_SYS_NICE = 14, 23


def proc_status(pid):
    st = {}
    for line in open(f"/proc/{pid}/status"):
        k, _, v = line.partition(":")
        st[k] = v.split()
    return st


def as_nobody(d):
    """A directory nobody owns (the daemon's home for the run); its parents must be traversable."""
    os.chown(d, NOBODY, NOBODY)
    p = d
    while p != "/":
        p = os.path.dirname(p)
        if os.stat(p).st_mode & 0o001 == 0:
            skip(f"{p} is not traversable by other users (mode {os.stat(p).st_mode & 0o777:o})")


def sample_while_running(p, probe, timeout=20):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and p.poll() is None:
        try:
            r = probe()
        except OSError:  # a thread or the process went away between listing and reading
            r = None
        if r is not None:
            return r
        time.sleep(0.02)
    return None


def case_nonroot():
    drop = ["setpriv", "--reuid", str(NOBODY), "--regid", str(NOBODY), "--clear-groups"]
    if subprocess.run(drop + ["true"], capture_output=True).returncode != 0:
        skip("setpriv cannot drop to uid/gid 65534 here")
    # (a) The shipped default config, sim backend, 2 trials of 2 s, as nobody without capabilities.
    d = workdir("nonroot_run")
    as_nobody(d)
    state = os.path.join(d, "state")
    p = daemon(DEFAULT, state, ["--trials", "2", "--quiet"], wrap=drop)
    st = sample_while_running(p, lambda: proc_status(p.pid) if os.path.basename(os.readlink(f"/proc/{p.pid}/exe")) == "pmilcd" else None)
    out, err = finish(p)
    check(st is not None, "saw the running pmilcd")
    check(set(st["Uid"]) == {str(NOBODY)} and set(st["Gid"]) == {str(NOBODY)} and st.get("Groups", []) == [],
          f"runs as uid/gid {NOBODY}, no groups (Uid {st['Uid']}, Gid {st['Gid']})")
    check(int(st["CapEff"][0], 16) == 0 and int(st["CapPrm"][0], 16) == 0, f"no capabilities (CapEff {st['CapEff'][0]})")
    check(p.returncode == 0 and re.search(r"stopped after 2 trials", out) is not None,
          f"completed its 2 trials, exit 0 ({p.returncode}: {out.strip()[-160:]} {err.strip()[-160:]})")
    f = os.path.join(state, "learning.state")
    check(os.stat(f).st_uid == NOBODY and os.stat(f).st_mode & 0o777 == 0o600, "state file written by nobody, 0600")

    # (b) --realtime, policy "enforce" (default.toml), no capabilities: exit 3, one line, nothing on disk.
    d = workdir("nonroot_rt_refused")
    as_nobody(d)
    state = os.path.join(d, "state")
    p = daemon(DEFAULT, state, ["--trials", "1", "--quiet", "--realtime"], wrap=drop)
    out, err = finish(p)
    lines = err.strip().splitlines()
    rt = [x for x in lines if "realtime" in x]
    print("stderr:", *lines, sep="\n  ")
    check(p.returncode == 3, f"--realtime without CAP_SYS_NICE: exit 3 ({p.returncode})")
    check(len(rt) == 1 and "CAP_SYS_NICE" in rt[0] and "SCHED_FIFO" in rt[0] and "enforce" in rt[0],
          f"exactly one realtime line, naming SCHED_FIFO, CAP_SYS_NICE and the policy ({len(rt)} lines)")
    others = [x for x in lines if "realtime" not in x]
    check(all(x.startswith("pmilcd: no state file") for x in others), f"no other line but the start note ({others})")
    check(out.strip() == "", f"nothing on stdout ({out.strip()[:120]})")
    check(not os.path.exists(state), f"nothing written: no state directory ({os.listdir(d)})")

    # (c) The same with CAP_SYS_NICE + CAP_IPC_LOCK as ambient capabilities (bounding set: only
    # those two, as docs/pmilcd.service): SCHED_FIFO 80 on exactly one thread, memory locked.
    caps = drop + ["--inh-caps=-all,+sys_nice,+ipc_lock", "--ambient-caps=+sys_nice,+ipc_lock",
                   "--bounding-set=-all,+sys_nice,+ipc_lock"]
    if subprocess.run(caps + ["true"], capture_output=True).returncode != 0:
        skip("setpriv cannot grant ambient capabilities here")
    d = workdir("nonroot_rt_caps")
    as_nobody(d)
    cfg = write_config(d)
    p = daemon(cfg, os.path.join(d, "state"), ["--trials", "3", "--quiet", "--realtime", "--priority", "80"], wrap=caps)

    def fifo_threads():
        if os.path.basename(os.readlink(f"/proc/{p.pid}/exe")) != "pmilcd":
            return None
        pol = {int(t): (os.sched_getscheduler(int(t)), os.sched_getparam(int(t)).sched_priority)
               for t in os.listdir(f"/proc/{p.pid}/task")}
        return (pol, proc_status(p.pid)) if any(v == (os.SCHED_FIFO, 80) for v in pol.values()) else None  # the loop raised
    got = sample_while_running(p, fifo_threads)
    out, err = finish(p)
    check(got is not None, f"a SCHED_FIFO thread seen while running ({err.strip()[-300:]})")
    pol, st = got
    fifo = [t for t, v in pol.items() if v == (os.SCHED_FIFO, 80)]
    # Since issue 17 the I/O threads (LCM publish/receive, state saving, the main thread) run SCHED_FIFO
    # realtime.io_priority (default 60) under --realtime; before, "the others SCHED_OTHER" held.
    check(len(fifo) == 1 and all(v in ((os.SCHED_FIFO, 60), (os.SCHED_OTHER, 0)) for t, v in pol.items() if t not in fifo),
          f"exactly one thread SCHED_FIFO 80, the I/O threads FIFO 60 ({pol})")
    want = (1 << CAP_IPC_LOCK) | (1 << CAP_SYS_NICE)
    check(set(st["Uid"]) == {str(NOBODY)} and int(st["CapEff"][0], 16) == want and int(st["CapBnd"][0], 16) == want,
          f"uid {NOBODY} with CapEff = CapBnd = CAP_SYS_NICE|CAP_IPC_LOCK ({st['CapEff'][0]}, {st['CapBnd'][0]})")
    check(p.returncode == 0 and "stopped after 3 trials" in out, f"3 trials, exit 0 ({p.returncode})")
    if asan_build(PMILCD):  # ASan's mlockall interceptor is a no-op that returns 0 (its shadow cannot be locked)
        print(f"skip memory really locked: an ASan build locks nothing by design (VmLck {' '.join(st['VmLck'])})")
    else:
        check(int(st["VmLck"][0]) > 0, f"memory really locked: VmLck {' '.join(st['VmLck'])}")
    check("realtime: memory locked" in err and "realtime: SCHED_FIFO priority 80" in err and "refused" not in err,
          "stderr: memory locked, SCHED_FIFO 80 granted, nothing refused")
    print(f"RESULT nonroot: runs as nobody; refused --realtime = exit 3 + 1 line, nothing written; "
          f"with 2 caps: SCHED_FIFO 80 on tid {fifo[0]}")


# ------------------------------------------------------------------ 4. state directory
def case_state_modes():
    d = workdir("state_modes")
    state = os.path.join(d, "state")
    p = daemon(write_config(d), state, ["--trials", "2", "--quiet"], preexec_fn=lambda: os.umask(0))
    um = sample_while_running(p, lambda: proc_status(p.pid).get("Umask"))
    out, err = finish(p)
    check(p.returncode == 0, f"exit 0 ({p.returncode}: {err.strip()[-200:]})")
    check(um == ["0000"], f"the daemon ran with umask {um}")
    dm, fm = os.stat(state).st_mode & 0o7777, os.stat(os.path.join(state, "learning.state")).st_mode & 0o7777
    check(dm == 0o700, f"state dir created {dm:04o} (want 0700)")
    check(fm == 0o600, f"state file {fm:04o} (want 0600)")
    check(os.listdir(state) == ["learning.state"], f"nothing else in it ({os.listdir(state)})")
    print(f"RESULT state_modes: umask 000 → dir {dm:04o}, file {fm:04o}")


def tree_digest(root):
    """Names, modes, sizes, mtimes and contents of everything under root (lstat: links as links)."""
    s = os.lstat(root)
    out = [(".", s.st_mode, s.st_mtime_ns)]
    for dirpath, dirs, files in os.walk(root):
        for n in sorted(dirs + files):
            p = os.path.join(dirpath, n)
            s = os.lstat(p)
            h = hashlib.sha256(open(p, "rb").read()).hexdigest() if os.path.isfile(p) and not os.path.islink(p) else ""
            out.append((os.path.relpath(p, root), s.st_mode, s.st_size, s.st_mtime_ns, h))
    return sorted(out)


def refused_run(name, cfg, state, guard, what):
    """Starts 2 trials with STATE; asserts the daemon refused it at start-up (exit 2, one line naming
    `what`, no trial, no event but none needed) and guard unchanged. Until issue 19 item 7 the daemon
    ran on and every save was refused at the trial boundaries (exit 0, learning lost on stop): that
    assertion measured the old behaviour the issue calls a defect, so it now asserts the refusal."""
    before = tree_digest(guard)
    p = daemon(cfg, state, ["--trials", "2", "--quiet", "--lcm-url", URL])
    out, err = finish(p)
    lines = err.strip().splitlines()
    check(p.returncode == 2, f"{name}: refused at start, exit 2 ({p.returncode}: {err.strip()[-200:]})")
    check(len(lines) == 1 and what in lines[0], f"{name}: one line '{what}': {lines}")
    check(out.strip() == "", f"{name}: no trial ran")
    check(tree_digest(guard) == before, f"{name}: the symlink's target tree is untouched (names, bytes, modes, mtimes)")
    return err


def case_state_symlinks():
    d = workdir("state_symlinks")
    cfg = write_config(d)
    # A valid state file of these settings to point the links at: the daemon would resume
    # from it (reading through a link is allowed) and then want to write it.
    seed = os.path.join(d, "seed")
    p = daemon(cfg, seed, ["--trials", "1", "--quiet"])
    finish(p)
    check(p.returncode == 0 and os.path.exists(os.path.join(seed, "learning.state")), "seed state file written")
    # (a) --state-dir is a symlink to a real directory holding the state file.
    target = os.path.join(d, "target_dir")
    shutil.copytree(seed, target)
    link = os.path.join(d, "state_link")
    os.symlink(target, link)
    refused_run("symlinked dir", cfg, link, target, "is a symlink or not a directory")
    # (b) the state file is a symlink to a valid state file elsewhere.
    victim_dir = os.path.join(d, "victim")
    shutil.copytree(seed, victim_dir)
    state = os.path.join(d, "state_b")
    os.makedirs(state, mode=0o700)
    os.symlink(os.path.join(victim_dir, "learning.state"), os.path.join(state, "learning.state"))
    refused_run("symlinked file", cfg, state, victim_dir, "learning.state is a symlink, not a regular file")
    check(os.listdir(state) == ["learning.state"] and os.path.islink(os.path.join(state, "learning.state")),
          "symlinked file: the link itself stays, no temp file beside it")
    # (c) a dangling symlink: the daemon must not create its target.
    state = os.path.join(d, "state_c")
    os.makedirs(state, mode=0o700)
    ghost = os.path.join(d, "ghost_dir")
    os.makedirs(ghost)
    os.symlink(os.path.join(ghost, "created.state"), os.path.join(state, "learning.state"))
    refused_run("dangling link", cfg, state, ghost, "learning.state is a symlink, not a regular file")
    check(os.listdir(ghost) == [], "dangling link: its target was not created")
    print("RESULT state_symlinks: symlinked dir, symlinked file, dangling link: refused at start, targets untouched")


# ------------------------------------------------------------------ 5. systemd unit
def case_service_unit():
    unit = os.path.join(REPO, "docs", "pmilcd.service")
    keys = {}
    section = None
    text = open(unit).read().replace("\\\n", " ")
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith(("#", ";")):
            continue
        if line.startswith("["):
            section = line.strip("[]")
            continue
        k, _, v = line.partition("=")
        keys.setdefault((section, k.strip()), []).append(v.strip())
    svc = {k: v for (s, k), v in keys.items() if s == "Service"}
    caps = {"CAP_SYS_NICE", "CAP_IPC_LOCK"}
    check(svc.get("NoNewPrivileges") == ["yes"], f"NoNewPrivileges=yes ({svc.get('NoNewPrivileges')})")
    for k in ("CapabilityBoundingSet", "AmbientCapabilities"):
        got = set(" ".join(svc.get(k, [])).split())
        check(got == caps, f"{k} = exactly CAP_SYS_NICE CAP_IPC_LOCK ({sorted(got)})")
    user = svc.get("User", [""])[-1]
    check(user not in ("", "root", "0") and svc.get("Group", ["x"])[-1] not in ("root", "0"), f"non-root User={user}")
    check(svc.get("ProtectSystem") == ["strict"] and svc.get("StateDirectoryMode") == ["0700"],
          "ProtectSystem=strict, StateDirectoryMode=0700")
    exe = svc["ExecStart"][0].split()
    check(exe[exe.index("--state-dir") + 1] == "/var/lib/" + svc["StateDirectory"][0],
          "ExecStart --state-dir is the StateDirectory= (the only writable path under ProtectSystem=strict)")
    helptext = subprocess.run([PMILCD, "--help"], capture_output=True, text=True).stdout
    flags = [a for a in exe if a.startswith("--")]
    check(all(f in helptext for f in flags), f"every ExecStart flag is a pmilcd flag ({flags})")
    if shutil.which("systemd-analyze") is None:
        print("note: systemd-analyze not found; the unit was parsed only")
    else:
        # verify needs an executable ExecStart: a copy pointing at this build's pmilcd.
        d = workdir("service_unit")
        copy = os.path.join(d, "pmilcd.service")
        open(copy, "w").write(open(unit).read().replace(exe[0], PMILCD))
        r = subprocess.run(["systemd-analyze", "verify", copy], capture_output=True, text=True)
        msgs = [x for x in (r.stdout + r.stderr).splitlines() if x.strip()]
        check(r.returncode == 0 and not msgs, f"systemd-analyze verify: rc {r.returncode}, {msgs}")
    print(f"RESULT service_unit: NoNewPrivileges, caps = {sorted(caps)}, User={user}, verify clean")


CASES = dict(ttl_default=case_ttl_default, commands_off=case_commands_off, nonroot=case_nonroot,
             state_modes=case_state_modes, state_symlinks=case_state_symlinks, service_unit=case_service_unit)
if __name__ == "__main__":
    if CASE not in CASES:
        fail(f"unknown case {CASE}; known: {sorted(CASES)}")
    CASES[CASE]()
