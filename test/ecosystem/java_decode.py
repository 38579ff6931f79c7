"""The jar of every LCM type (build/java/pmilc_lcmtypes.jar) against Java's own log reader: DecodeLog
(compiled here with javac) reads the recorded log (fixture ecosystem_log) with lcm.logging.Log and
decodes each event with the jar's class of its fingerprint. Every PMILC_* event must decode, and
the per-channel counts and the 101st state's (trial, k, x_r1) must equal Python's lcm.EventLog +
pmilc_lcm reading of the same file.

usage: java_decode.py JAVAC JAVA LCM_JAR TYPES_JAR LOG WORKDIR
"""
import collections
import os
import subprocess
import sys

javac, java, lcm_jar, types_jar, log, work = sys.argv[1:7]
import lcm  # noqa: E402

from pmilc_tools.lcm_types import import_types  # noqa: E402

t = import_types("pmilc_lcm", "java_decode")
failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what, flush=True)
    failures += not ok


classes = os.path.join(work, "java-decode")
os.makedirs(classes, exist_ok=True)
src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "DecodeLog.java")
subprocess.run([javac, "-nowarn", "-cp", lcm_jar, "-d", classes, src], check=True)
r = subprocess.run([java, "-cp", os.pathsep.join([classes, lcm_jar, types_jar]), "DecodeLog", log, types_jar],
                   capture_output=True, text=True, timeout=120)
print(r.stdout + r.stderr)
check(r.returncode == 0, f"DecodeLog exit {r.returncode}")
java_counts, undecodable, first = {}, {}, None
for line in r.stdout.splitlines():
    f = line.split()
    if f[0] == "state100":
        first = (int(f[1]), int(f[2]), float(f[3]))
    elif f[0] == "undecodable":
        undecodable[f[1]] = int(f[2])
    else:
        java_counts[f[0]] = int(f[2])

py_counts, py_first = collections.Counter(), None
for ev in lcm.EventLog(log, "r"):
    if ev.channel.startswith("PMILC_"):
        py_counts[ev.channel] += 1
        if ev.channel == "PMILC_STATE" and py_counts[ev.channel] == 101:
            m = t.pmilc_state_t.decode(ev.data)
            py_first = (m.trial, m.k, m.x_r1)
check(py_counts["PMILC_STATE"] > 900 and {"PMILC_CONFIG", "PMILC_BUFFERS", "PMILC_TRIAL", "PMILC_EVENT"} <= set(py_counts),
      f"the log holds every PMILC channel ({dict(py_counts)})")
check(not any(c.startswith("PMILC_") for c in undecodable), f"no PMILC_* event is undecodable in Java ({undecodable})")
check({c: n for c, n in java_counts.items() if c.startswith("PMILC_")} == dict(py_counts),
      "Java decoded as many events per channel as Python reads")
check(first == py_first and first[2] != 0.0, f"101st state (trial, k, x_r1): Java {first}, Python {py_first} (exact: "
      "Double.toString and repr both round-trip)")
sys.exit(1 if failures else 0)
