"""Shared helpers of the replay case scripts (run inside a network namespace): checks that count
failures, subprocess runs with the namespace's LCM URL, an lcm-logger recording, log rewrites."""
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

    def record(self, log, producer):
        """lcm-logger records while producer() runs; stopped with SIGINT (its clean stop)."""
        lg = subprocess.Popen([os.path.join(self.lcmbin, "lcm-logger"), "-f", "--lcm-url", URL, log], env=self.env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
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
