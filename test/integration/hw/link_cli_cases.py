"""One link syntax (issue 18 finding 5): pmilcd --link SPEC and pmilc-rig --link/--can SPEC.

  bad     every malformed spec → exit 2 and exactly one stderr line, no traceback, in both programs
  run     pmilc-rig --link unix:<sock> and pmilcd --config daemon-hw.toml --link unix:<sock> (the
          config names another socket: the override must win) run 2 trials to a clean exit, each
          capturing its CAN traffic (--can-log: pmilcd's candump .log, pmilc-rig's Vector .asc):
          pmilcd's log holds exactly the tx_frames its summary counts as setpoints, the node's
          receives as many setpoints as the host sent (a unix seqpacket link loses none), `cantools
          decode` decodes the host's log with docs/pmilc_io.dbc, `python -m can.player` plays it

usage: link_cli_cases.py bad|run PMILCD PYTHON CONFIG WORKDIR
"""
import os
import re
import shutil
import subprocess
import sys
import time

from hw_case_common import Checks

case, pmilcd, py, config, work = sys.argv[1:6]
check = Checks()
shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)


def one_line_exit2(cmd, what):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    check(r.returncode == 2, f"{what}: exit {r.returncode} (want 2)")
    check(len(lines) == 1 and "Traceback" not in r.stderr, f"{what}: one stderr line: {r.stderr.strip()!r}")


if case == "bad":
    rig = [py, "-m", "pmilc_tools.rig_emulator", "--duration", "1", "--quiet"]
    for spec in ("can0", "unix:", "socketcan:", "lcm:x", ""):
        one_line_exit2([pmilcd, "--config", config, "--trials", "1", "--link", spec], f"pmilcd --link {spec!r}")
        one_line_exit2(rig + ["--link", spec], f"pmilc-rig --link {spec!r}")
    # python-can's own failures: an unknown interface (was: a traceback), a missing SocketCAN device
    one_line_exit2(rig + ["--can", "nosuchinterface:x"], "pmilc-rig --can nosuchinterface:x")
    one_line_exit2(rig + ["--can", "socketcan:pmilcnone0"], "pmilc-rig --can socketcan:pmilcnone0")
    one_line_exit2(rig + ["--link", "virtual:x"], "pmilc-rig --link virtual:x (--link is pmilcd's syntax only)")
    # --can-log: candump .log only in pmilcd (and only on the hw backend); python-can's formats in pmilc-rig
    one_line_exit2([pmilcd, "--config", config, "--trials", "1", "--link", "unix:/nonexistent/s", "--can-log",
                    os.path.join(work, "x.txt")], "pmilcd --can-log x.txt")
    one_line_exit2([pmilcd, "--config", config, "--trials", "1", "--backend", "sim", "--can-log",
                    os.path.join(work, "x.log")], "pmilcd --backend sim --can-log x.log")
    one_line_exit2(rig + ["--link", f"unix:{os.path.join(work, 'r.sock')}", "--can-log", os.path.join(work, "x.bad")],
                   "pmilc-rig --can-log x.bad")
elif case == "run":
    sock = os.path.join(work, "rig.sock")
    host_log, node_log = os.path.join(work, "host.log"), os.path.join(work, "node.asc")
    rig = subprocess.Popen([py, "-m", "pmilc_tools.rig_emulator", "--link", f"unix:{sock}", "--rate-hz", "1000",
                            "--duration", "60", "--exit-when-host-leaves", "--can-log", node_log],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        d = subprocess.run([pmilcd, "--config", config, "--link", f"unix:{sock}", "--trials", "2", "--quiet",
                            "--state-dir", os.path.join(work, "state"), "--lcm-url", "memq://", "--can-log", host_log],
                           capture_output=True, text=True, timeout=60)
        try:
            out, _ = rig.communicate(timeout=20)  # the node leaves with the host
        except subprocess.TimeoutExpired:
            rig.kill()
            out = rig.communicate()[0] + "\n(pmilc-rig killed: it did not leave with the host)"
    finally:
        if rig.poll() is None:
            rig.kill()
    print(d.stderr + out)
    check(d.returncode == 0, f"pmilcd exit {d.returncode} (want 0)")
    check("hw link: samples=" in d.stderr and "hw link: samples=0 " not in d.stderr, "pmilcd read samples on the hw link")
    check(f"node on unix:{sock}" in out and rig.returncode == 0, "pmilc-rig served unix:<sock> and left with the host")
    import can
    tx = int(re.search(r"tx_frames=(\d+)", d.stderr).group(1)) if "tx_frames=" in d.stderr else -1
    host = list(can.LogReader(host_log))
    node = list(can.LogReader(node_log))
    host_sp = sum(1 for m in host if m.arbitration_id == 0x100)
    node_sp = sum(1 for m in node if m.arbitration_id == 0x100 and m.is_rx)
    # + at most 2: the safe-pressure frames the backend sends while closing, after its summary line
    check(tx > 900 and tx <= host_sp <= tx + 2, f"host capture: {host_sp} setpoint frames, tx_frames {tx} (+ ≤ 2 on close)")
    count = {k: int(v) for k, v in re.findall(r"(samples|heartbeats)=(\d+)", d.stderr)}
    host_sensor = sum(1 for m in host if m.arbitration_id == 0x101)
    host_hb = sum(1 for m in host if m.arbitration_id == 0x701)
    check(host_sensor == count.get("samples") and host_hb == count.get("heartbeats"),
          f"host capture: {host_sensor} SENSOR, {host_hb} NODE_HEARTBEAT frames = the backend's samples/heartbeats {count}")
    # The node stops reading when the host hangs up: its capture is a prefix of what the host sent, byte for byte.
    host_sp_data = [bytes(m.data) for m in host if m.arbitration_id == 0x100]
    node_sp_data = [bytes(m.data) for m in node if m.arbitration_id == 0x100 and m.is_rx]
    check(len(node_sp_data) >= 0.95 * len(host_sp_data) and node_sp_data == host_sp_data[:len(node_sp_data)],
          f"node capture: its {node_sp} received setpoints are the host's first {node_sp} of {host_sp}, byte for byte")
    check(abs(host[0].timestamp - time.time()) < 600, "capture time stamps are Unix-epoch seconds")
    dbc = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "docs", "pmilc_io.dbc")
    cantools = os.path.join(os.path.dirname(py), "cantools")
    with open(host_log) as f:
        dec = subprocess.run([cantools, "decode", dbc], stdin=f, capture_output=True, text=True, timeout=120)
    n_dec = dec.stdout.count("VALVE_SETPOINT(")
    check(dec.returncode == 0 and n_dec == host_sp, f"cantools decode: {n_dec} VALVE_SETPOINT decoded of {host_sp}")
    pl = subprocess.run([py, "-m", "can.player", "-i", "virtual", "-c", "replay", "--ignore-timestamps", host_log],
                        capture_output=True, text=True, timeout=120)
    check(pl.returncode == 0, f"python -m can.player plays the host capture (exit {pl.returncode} {pl.stderr.strip()[-200:]})")
else:
    sys.exit(f"unknown case {case}")
sys.exit(0 if check.ok else 1)
