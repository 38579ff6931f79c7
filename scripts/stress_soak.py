"""make soak (issue 17 item 4; NOT in CI): pmilcd --realtime on the sim backend for DURATION seconds
with an LCM subscriber and lcm-logger attached, inside a private network namespace
(scripts/stress-soak.sh). Checks: 0 trips; RSS and open file descriptors flat after the first
minute (RSS growth ≤ 1 MiB, the fd count unchanged); the log replays bit-exactly at the end
(pmilc-replay --verify over every tick; a recording that lost datagrams is reported with the
kernel's drop count, not judged as a replay failure). Figures go to WORK/soak.json.
usage: stress_soak.py BUILD DURATION_S CONFIG WORK
"""
import json
import os
import re
import select
import signal
import subprocess
import sys
import threading
import time

import lcm

BUILD, DURATION, CONFIG, WORK = sys.argv[1], float(sys.argv[2]), sys.argv[3], sys.argv[4]
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
URL = "udpm://239.255.76.67:7667?ttl=0"
LOGGER_URL = URL + "&recv_buf_size=4194304"  # as test/replay/replay_util.py: a starved logger catches up
SAMPLE_S = 10.0
WARMUP_S = 60.0


def rcvbuf_errors():
    rows = [line.split() for line in open("/proc/net/snmp") if line.startswith("Udp:")]
    return int(rows[1][rows[0].index("RcvbufErrors")])


def proc_figures(pid):
    st = dict(line.split(":", 1) for line in open(f"/proc/{pid}/status"))
    return int(st["VmRSS"].split()[0]), len(os.listdir(f"/proc/{pid}/fd"))


subprocess.run(["rm", "-rf", WORK])  # a fresh state dir: the soak starts from trial 1
os.makedirs(WORK)
log = os.path.join(WORK, "soak.lcmlog")
lcmbin = os.path.join(ROOT, ".venv/lib/python3.11/site-packages/bin")
drops0 = rcvbuf_errors()
# SCHED_FIFO 50 where permitted (as the replay tests' recorder: liblcm's 30-message queue overflows when
# a SCHED_OTHER logger's main thread is starved ≥ 30 ms at 1 kHz).
fifo = ["chrt", "-f", "50"] if subprocess.run(["chrt", "-f", "1", "true"], capture_output=True).returncode == 0 else []
logger = subprocess.Popen(fifo + [os.path.join(lcmbin, "lcm-logger"), "-f", "-q", "--lcm-url", LOGGER_URL, log])
counts = {"PMILC_STATE": 0, "PMILC_TRIAL": 0}
lc = lcm.LCM(URL)
for ch in counts:
    lc.subscribe(ch, lambda c, d: counts.__setitem__(c, counts[c] + 1))
stop = threading.Event()


def pump():
    while not stop.is_set():
        if select.select([lc.fileno()], [], [], 0.1)[0]:
            lc.handle()


threading.Thread(target=pump, daemon=True).start()
time.sleep(1.0)
d = subprocess.Popen([os.path.join(BUILD, "bin/pmilcd"), "--config", CONFIG, "--realtime", "--trials", "0", "--lcm-url", URL,
                      "--state-dir", os.path.join(WORK, "state"), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                     text=True)
t0, samples = time.monotonic(), []
print(f"soak: {DURATION:.0f} s, pmilcd pid {d.pid}; load {open('/proc/loadavg').read().split()[:3]}", flush=True)
while time.monotonic() - t0 < DURATION and d.poll() is None:
    time.sleep(SAMPLE_S)
    try:
        rss, fds = proc_figures(d.pid)
    except FileNotFoundError:
        break
    samples.append((round(time.monotonic() - t0, 1), rss, fds))
    if len(samples) % 30 == 0:
        print(f"soak: t {samples[-1][0]:.0f} s, RSS {rss} kB, fds {fds}, states received {counts['PMILC_STATE']}, "
              f"load {open('/proc/loadavg').read().split()[0]}", flush=True)
d.send_signal(signal.SIGINT)
out, err = d.communicate(timeout=60)
time.sleep(1.0)
stop.set()
logger.send_signal(signal.SIGINT)
logger.wait(timeout=30)
drops = rcvbuf_errors() - drops0

fails = []
st = re.search(r"stopped after (\d+) trials .*?, (\d+) ticks, overruns (\d+), lateness p50 (\S+) us p99 (\S+) us max (\S+) us, "
               r"trips (\d+)", out)
if not st:
    fails.append(f"no stop summary (exit {d.returncode}): {err.strip()[-300:]}")
trials, ticks, overruns, p50, p99, mx, trips = (st.groups() if st else (0,) * 7)
if st and int(trips) != 0:
    fails.append(f"{trips} trips: " + "; ".join(x for x in err.splitlines() if "supervisor trip" in x)[:600])
late = [s for s in samples if s[0] >= WARMUP_S]
rss_growth = (late[-1][1] - late[0][1]) if len(late) >= 2 else None
fd_set = sorted({s[2] for s in late})
if rss_growth is None or rss_growth > 1024:
    fails.append(f"RSS not flat after {WARMUP_S:.0f} s: growth {rss_growth} kB")
if len(fd_set) != 1:
    fails.append(f"open fds changed after {WARMUP_S:.0f} s: {fd_set}")
vj = os.path.join(WORK, "verify.json")
v = subprocess.run([os.path.join(BUILD, "bin/pmilc-replay"), log, "--verify", "--json", vj], capture_output=True, text=True)
res = json.load(open(vj)) if os.path.exists(vj) else {}
if v.returncode != 0 or res.get("status") != "identical":
    why = f"--verify: exit {v.returncode}, {res.get('status')} at trial {res.get('trial')} k {res.get('k')}: {v.stderr.strip()[-300:]}"
    fails.append(why + (f" (the kernel dropped {drops} datagrams to the logger: a recording loss)" if drops else ""))
summary = {"duration_s": DURATION, "trials": int(trials), "ticks": int(ticks), "overruns": int(overruns),
           "lateness_us": {"p50": float(p50), "p99": float(p99), "max": float(mx)}, "trips": int(trips),
           "rss_kB_first_last_after_warmup": [late[0][1], late[-1][1]] if late else None, "rss_growth_kB": rss_growth,
           "fds_after_warmup": fd_set, "states_received_by_subscriber": counts["PMILC_STATE"],
           "verify": {"status": res.get("status"), "ticks": res.get("ticks"), "ticks_per_s": res.get("ticks_per_s")},
           "logger_kernel_drops": drops, "samples": samples, "failures": fails,
           "loadavg_end": open("/proc/loadavg").read().split()[:3]}
json.dump(summary, open(os.path.join(WORK, "soak.json"), "w"), indent=1)
print(f"soak: {trials} trials, {ticks} ticks, trips {trips}, overruns {overruns}, lateness p50 {p50} p99 {p99} max {mx} µs; "
      f"RSS {summary['rss_kB_first_last_after_warmup']} kB (growth {rss_growth} kB), fds {fd_set}; subscriber got "
      f"{counts['PMILC_STATE']} states; --verify {res.get('status')} over {res.get('ticks')} ticks; logger drops {drops}")
for f in fails:
    print("FAIL " + f)
sys.exit(1 if fails else 0)
