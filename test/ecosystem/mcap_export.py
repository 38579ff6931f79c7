"""pmilc-export LOG --mcap OUT (the venv's console script) on the recorded log (fixture ecosystem_log),
read back with the mcap package's own reader: per channel the message count equals the LCM log's,
one field per channel decodes to the value Python's LCM decoder gives for the same event, log time
= utime (µs → ns), each channel's JSON Schema (generated from the .lcm file) names exactly the
message's fields and carries the .lcm comments (units); a log with no pmilc type → one line, exit 2.

usage: mcap_export.py VENV_BIN LOG WORKDIR
"""
import collections
import json
import os
import subprocess
import sys

import lcm
from mcap.reader import make_reader

from pmilc_tools.lcm_types import import_types

venv_bin, log, work = sys.argv[1:4]
t = import_types("pmilc_lcm", "mcap_export")
failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    failures += not ok


out = os.path.join(work, "run.mcap")
r = subprocess.run([os.path.join(venv_bin, "pmilc-export"), log, "--mcap", out], capture_output=True, text=True,
                   timeout=120, env={"PATH": "/usr/bin:/bin"})
print(r.stderr.strip())
check(r.returncode == 0, f"pmilc-export exit {r.returncode} (clean environment)")

FIELD = {"PMILC_STATE": ("pmilc_state_t", "x_r1"), "PMILC_TRIAL": ("pmilc_trial_t", "max_abs_z1"),
         "PMILC_EVENT": ("pmilc_event_t", "text"), "PMILC_BUFFERS": ("pmilc_buffers_t", "controller_kind"),
         "PMILC_CONFIG": ("pmilc_config_t", "text_hash")}
want_counts, want_first = collections.Counter(), {}
for ev in lcm.EventLog(log, "r"):
    if ev.channel in FIELD:
        want_counts[ev.channel] += 1
        if ev.channel not in want_first or (ev.channel == "PMILC_STATE" and want_counts[ev.channel] == 101):
            m = getattr(t, FIELD[ev.channel][0]).decode(ev.data)
            want_first[ev.channel] = (getattr(m, FIELD[ev.channel][1]), m.utime * 1000)

got_counts, got_first, schema_ok = collections.Counter(), {}, []
with open(out, "rb") as f:
    reader = make_reader(f)
    for schema, channel, message in reader.iter_messages():
        d = json.loads(message.data)
        got_counts[channel.topic] += 1
        if channel.topic not in got_first or (channel.topic == "PMILC_STATE" and got_counts[channel.topic] == 101):
            got_first[channel.topic] = (d[FIELD[channel.topic][1]], message.log_time)
        if got_counts[channel.topic] == 1:
            sch = json.loads(schema.data)
            schema_ok.append(schema.encoding == "jsonschema" and channel.message_encoding == "json"
                             and set(sch["properties"]) == set(d) and "[m]" in json.dumps(sch) if channel.topic ==
                             "PMILC_STATE" else set(sch["properties"]) == set(d))
check(dict(got_counts) == dict(want_counts) and want_counts["PMILC_STATE"] > 900,
      f"message counts per channel equal the LCM log's ({dict(got_counts)})")
for ch in FIELD:
    check(got_first.get(ch) == want_first.get(ch),
          f"{ch}.{FIELD[ch][1]} and log time: MCAP {got_first.get(ch)!r:.80}, LCM {want_first.get(ch)!r:.80}")
check(len(schema_ok) == len(FIELD) and all(schema_ok), "each schema names the message's fields (STATE's with units)")

other = os.path.join(work, "other.lcmlog")
w = lcm.EventLog(other, "w", overwrite=True)
w.write_event(1, "X", b"12345678abc")
w.close()
r = subprocess.run([os.path.join(venv_bin, "pmilc-export"), other, "--mcap", os.path.join(work, "o.mcap")],
                   capture_output=True, text=True, timeout=60)
check(r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, f"no pmilc type: exit {r.returncode}, one line")
sys.exit(1 if failures else 0)
