"""Shared helpers of the replay case scripts (run inside a network namespace): checks that count
failures, subprocess runs with the namespace's LCM URL, an lcm-logger recording, log rewrites."""
import json
import os
import signal
import subprocess
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0"   # the only address used, inside the namespace
# The recorder's socket asks for a 4 MiB receive buffer (the kernel grants up to net.core.rmem_max,
# 4 MiB here, ≈ 6 s of 1 kHz telemetry) instead of the 208 KiB default (≈ 0.3 s): a logger starved by
# a loaded host then catches up instead of losing datagrams.
LOGGER_URL = URL + "&recv_buf_size=4194304"
STARVED_NS = 30_000_000  # run-queue wait of the logger that can overflow liblcm's 30-message queue at 1 kHz


def fifo_prefix(priority=50):
    """chrt -f PRIORITY where this host permits SCHED_FIFO, else []. The recorder runs there: lcm-logger
    takes datagrams in on a receive thread and queues at most 30 per subscription for its main thread
    (liblcm's default queue capacity); a main thread starved ≥ 30 ms at 1 kHz by SCHED_OTHER load loses
    messages the kernel delivered (issue 17: 880 of 2 012 under stress-ng, RcvbufErrors 0)."""
    ok = subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    return ["chrt", "-f", str(priority)] if ok and os.environ.get("PMILC_TEST_NO_RT") != "1" else []


def realtime_flags():
    """["--realtime"] for pmilcd where SCHED_FIFO is permitted: a SCHED_OTHER daemon stalled past its
    stale window under stress-ng and tripped (issue 17), which is the host, not what a replay test checks."""
    return ["--realtime"] if fifo_prefix() else []


def lcm_sockets():
    """UDP sockets bound to LCM's port 7667 in this namespace (/proc/net/udp, port in hex)."""
    with open("/proc/net/udp") as f:
        return sum(1 for line in f if line.split()[1].endswith(":1DF3"))


def run_queue_wait_ns(pid):
    """Time the threads of pid spent runnable but not running (/proc/PID/task/*/schedstat, 2nd field)."""
    total = 0
    for t in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{t}/schedstat") as f:
                total += int(f.read().split()[1])
        except (OSError, IndexError, ValueError):
            pass
    return total


def udp_rcvbuf_errors():
    """The namespace's count of UDP datagrams the kernel dropped for a full socket receive buffer
    (/proc/net/snmp Udp RcvbufErrors; per network namespace): a loss it counts was the host's."""
    with open("/proc/net/snmp") as f:
        rows = [line.split() for line in f if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


class Cases:
    def __init__(self, pydir, lcmbin, pysrc):
        self.lcmbin = lcmbin
        self.env = dict(os.environ, LCM_DEFAULT_URL=URL, PYTHONPATH=os.pathsep.join([pydir, pysrc]))
        self.failures = 0

    def check(self, ok, what):
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            self.failures += 1

    def run(self, *args, **kw):
        p = subprocess.run(list(args), capture_output=True, text=True, env=self.env, timeout=120, **kw)
        return p.returncode, p.stdout, p.stderr

    def record(self, log, producer, prefix=None):
        """lcm-logger records while producer() runs; stopped with SIGINT (its clean stop).
        prefix: default fifo_prefix(50) (SCHED_FIFO 50 where permitted: neither SCHED_OTHER load nor the
        producer starves it). Returns the host's evidence of starving the recorder: (datagrams the kernel
        dropped for full receive buffers, the logger's run-queue wait [ns]) over the recording."""
        drops0, socks0 = udp_rcvbuf_errors(), lcm_sockets()
        lg = subprocess.Popen(list(fifo_prefix(50) if prefix is None else prefix) +
                              [os.path.join(self.lcmbin, "lcm-logger"), "-f", "-q", "--lcm-url", LOGGER_URL, log],
                              env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        # The logger has subscribed once its socket is bound (a fixed 1 s was too short under stress:
        # the first 200 messages went to no listener, IgnoredMulti 200); then its multicast join settles.
        deadline = time.monotonic() + 30.0
        while lcm_sockets() <= socks0 and time.monotonic() < deadline and lg.poll() is None:
            time.sleep(0.02)
        time.sleep(0.2)
        wait0 = run_queue_wait_ns(lg.pid)
        producer()
        time.sleep(0.5)  # the last messages reach the logger
        wait_ns = run_queue_wait_ns(lg.pid) - wait0
        lg.send_signal(signal.SIGINT)
        lg.wait(timeout=10)
        return udp_rcvbuf_errors() - drops0, wait_ns

    def record_complete(self, log, producer, complete, what, prefix=None, attempts=3):
        """record() until complete(log) holds, at most `attempts` times. A retry is allowed only with the
        host's evidence of a starved recorder (the failure is the host's, not the product's): datagrams
        the kernel dropped for full receive buffers, or ≥ STARVED_NS of run-queue wait of the logger
        (liblcm queues 30 messages per subscription: 30 ms at 1 kHz). A loss without that evidence fails
        the check at once. Returns (complete, the last attempt's evidence)."""
        for attempt in range(1, attempts + 1):
            drops, wait_ns = self.record(log, producer, prefix)
            if complete(log):
                if attempt > 1:
                    print(f"info: {what}: complete on attempt {attempt}")
                return True, (drops, wait_ns)
            starved = drops > 0 or wait_ns >= STARVED_NS
            print(f"info: {what}: attempt {attempt} lost messages; the kernel dropped {drops} datagrams for full "
                  f"receive buffers, the logger waited {wait_ns / 1e6:.1f} ms runnable on the run queue", flush=True)
            self.check(starved, f"{what}: the loss came with a starved recorder (host, not product)")
            if not starved:
                return False, (drops, wait_ns)
        return False, (drops, wait_ns)


def rewrite(src, dst, fn):
    """Copies a log event by event; fn(event) returns new data, None to drop, or the same."""
    r, w = lcm.EventLog(src, "r"), lcm.EventLog(dst, "w", overwrite=True)
    for ev in r:
        d = fn(ev)
        if d is not None:
            w.write_event(ev.timestamp, ev.channel, d)
    w.close()


def verify(cases, replay, work, log, *extra):
    """pmilc-replay LOG --verify: (exit code, stdout, stderr, its --json summary or {})."""
    j = os.path.join(work, "verify.json")
    if os.path.exists(j):
        os.remove(j)
    rc, out, err = cases.run(replay, log, "--verify", "--json", j, *extra)
    return rc, out, err, (json.load(open(j)) if os.path.exists(j) else {})


def states(log, state_t, channel="PMILC_STATE"):
    """The log's STATE messages, decoded, in log order."""
    return [state_t.decode(ev.data) for ev in lcm.EventLog(log, "r") if ev.channel == channel]


def repeated_samples(ms):
    """(trial, k) of the ticks whose sample repeats the previous tick's (same sample_sequence: a gap)."""
    return [(b.trial, b.k) for a, b in zip(ms, ms[1:]) if b.sample_sequence == a.sample_sequence]


def patch_state(state_t, tick, **fields):
    """An event rewriter (for rewrite) that sets fields of the STATE message at tick = (trial, k)."""
    def fn(ev):
        if ev.channel != "PMILC_STATE":
            return ev.data
        m = state_t.decode(ev.data)
        if (m.trial, m.k) != tick:
            return ev.data
        for f, v in fields.items():
            setattr(m, f, v)
        return m.encode()
    return fn
