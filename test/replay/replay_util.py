"""Shared helpers of the replay case scripts (run inside a network namespace): checks that count
failures, subprocess runs with the namespace's LCM URL, an lcm-logger recording, log rewrites."""
import json
import os
import signal
import subprocess
import time

import lcm

URL = "udpm://239.255.76.67:7667?ttl=0"   # the only address used, inside the namespace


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

    def record(self, log, producer, prefix=()):
        """lcm-logger records while producer() runs; stopped with SIGINT (its clean stop).
        prefix: e.g. chrt -f 50, so that a SCHED_FIFO daemon does not starve it (lost messages)."""
        lg = subprocess.Popen(list(prefix) + [os.path.join(self.lcmbin, "lcm-logger"), "-f", "--lcm-url", URL, log],
                              env=self.env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        time.sleep(1.0)  # the logger subscribes before the first message
        producer()
        time.sleep(0.5)  # the last messages reach the logger
        lg.send_signal(signal.SIGINT)
        lg.wait(timeout=10)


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
