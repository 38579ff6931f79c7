"""What every pmilcd test driver shares (daemon_cases.py, faults/fault_campaign.py,
security/security_cases.py): one verdict line per check, the ctest skip code, a fresh work dir."""
import os
import shutil
import sys


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        sys.exit(1)


def skip(msg):
    print("SKIP:", msg)
    sys.exit(77)  # SKIP_RETURN_CODE of every driver's ctest entry


def fresh_dir(root, name):
    d = os.path.join(root, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def receiving_url(url):
    """url with a 4 MiB socket receive buffer (the kernel grants up to net.core.rmem_max): ≈ 6 s of
    1 kHz telemetry instead of the default 208 KiB's ≈ 0.3 s, which a loaded host can starve a
    SCHED_OTHER Python subscriber for (issue 17: datagrams lost, the test failed on the host)."""
    return url + ("&" if "?" in url else "?") + "recv_buf_size=4194304" if url.startswith("udpm://") else url


class TelemetryBus:
    """Collects the daemon's telemetry on a thread (raw bytes; decoded after the run). The lcm
    module and the generated pmilc_lcm package must be importable (the driver puts them on sys.path)."""
    ALL = ("PMILC_STATE", "PMILC_EVENT", "PMILC_BUFFERS", "PMILC_TRIAL")

    def __init__(self, url, channels=ALL):
        import select
        import threading

        import lcm

        self.lc = lcm.LCM(receiving_url(url))
        self.raw = {c: [] for c in channels}
        for c in channels:
            # liblcm's default queue of 30 messages per subscription: a starved subscriber lost delivered ones.
            self.lc.subscribe(c, lambda ch, data: self.raw[ch].append(data)).set_queue_capacity(100_000)
        self.stop = False

        def run():
            while not self.stop:
                if select.select([self.lc.fileno()], [], [], 0.05)[0]:
                    self.lc.handle()

        self.t = threading.Thread(target=run, daemon=True)
        self.t.start()

    def close(self, linger=0.3):
        import time
        time.sleep(linger)  # the last messages are on the loopback already
        self.stop = True
        self.t.join()

    def states(self):
        from pmilc_lcm import pmilc_state_t
        return [pmilc_state_t.decode(d) for d in self.raw["PMILC_STATE"]]

    def events(self):
        from pmilc_lcm import pmilc_event_t
        return [pmilc_event_t.decode(d) for d in self.raw["PMILC_EVENT"]]

    def buffers(self):
        from pmilc_lcm import pmilc_buffers_t
        return {b.trial: b for b in (pmilc_buffers_t.decode(d) for d in self.raw["PMILC_BUFFERS"])}

    def trials(self):
        from pmilc_lcm import pmilc_trial_t
        return [pmilc_trial_t.decode(d) for d in self.raw["PMILC_TRIAL"]]


def write_config(d, base, edits=()):
    """A copy of config BASE in directory D with each (old, new) fragment replaced once; a fragment
    that is not in BASE fails the case (a silently unpatched config would test nothing). 0644:
    the security cases check the daemon's refusal of group/other-writable files separately."""
    text = open(base).read()
    for old, new in edits:
        if old not in text:
            fail(f"config fragment not found: {old!r}")
        text = text.replace(old, new, 1)
    path = os.path.join(d, "config.toml")
    with open(path, "w") as f:
        f.write(text)
    os.chmod(path, 0o644)
    return path
