"""pmilc_tools.rt_timing (pmilc-rig's timing helpers): the gap histogram's percentiles and counts on
known intervals, the collector paused and restored, and the emulator's --gap-stats / --realtime lines
from the real process over the pmilc_unix link. Expected values are the inputs' own statistics."""

from __future__ import annotations

import gc
import json
import os
import subprocess
import sys
import time

import can
import pytest

from pmilc_tools.io_codec import IoCodec
from pmilc_tools.rt_timing import GapStats, GcPaused

CODEC = IoCodec()
SENSOR_ID = CODEC.frame_id("SENSOR")


def test_gap_percentiles_max_and_over_limit():
    g = GapStats(limit_s=1.25e-3)
    t = 0.0
    g.event(t)
    for i in range(1000):  # 997 gaps of 1 ms, 2 of 2 ms, 1 of 7 ms
        t += 7e-3 if i == 500 else (2e-3 if i in (10, 20) else 1e-3)
        g.event(t)
    s = g.summary()
    assert s["gaps"] == 1000
    # 10 µs bins, upper edge reported: 1 ms lands in [1000, 1010] µs whatever the float rounding.
    assert 1000 <= s["p50_us"] <= 1010 and 1000 <= s["p99_us"] <= 1010
    assert 2000 <= s["p99_9_us"] <= 2010  # rank 999 of 1000: the second 2 ms gap
    assert s["max_us"] == pytest.approx(7000, abs=1e-6)  # exact, not binned
    assert s["over_limit"] == 3


def test_gc_paused_for_the_block_and_restored():
    assert gc.isenabled()
    with GcPaused() as p:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
    assert gc.isenabled() and gc.get_freeze_count() == 0 and p.cycles_found >= 0


def test_emulator_gap_stats_and_realtime_line(tmp_path):
    path, stats = str(tmp_path / "rig.sock"), str(tmp_path / "gaps.json")
    proc = subprocess.Popen([sys.executable, "-m", "pmilc_tools.rig_emulator", "--can", f"pmilc_unix:{path}", "--rate-hz", "500",
                             "--duration", "20", "--exit-when-host-leaves", "--realtime", "--gap-stats", stats],
                            stderr=subprocess.PIPE, text=True)
    try:
        bus = can.Bus(interface="pmilc_unix", channel=path, listen=False, connect_timeout=15.0)
        n, t_end = 0, time.monotonic() + 10.0
        while n < 200 and time.monotonic() < t_end:
            msg = bus.recv(timeout=0.05)
            n += msg is not None and msg.arbitration_id == SENSOR_ID
        bus.shutdown()
        assert proc.wait(timeout=10) == 0
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
    # Either granted or refused, one line says which (this host decides; both are valid outcomes).
    assert ("pmilc-rig: SCHED_FIFO 70, memory locked" in err) != ("SCHED_FIFO 70 not permitted" in err), err
    s = json.load(open(stats))
    assert "pmilc-rig: SENSOR gaps:" in err and s["gaps"] >= 199
    # 500 Hz: the median interval is the 2 ms period (absolute deadlines; a loaded host delays some).
    assert 1900 <= s["p50_us"] <= 2100, s
    assert s["max_us"] >= s["p99_us"] >= s["p50_us"]


def test_rt_priority_out_of_range_is_refused():
    p = subprocess.run([sys.executable, "-m", "pmilc_tools.rig_emulator", "--can", "virtual:x", "--rt-priority", "0"],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "--rt-priority 0: SCHED_FIFO priorities are 1-99" in p.stderr


def test_collect_in_slack_is_bounded_and_only_with_time_to_spare():
    # Cycles made inside the paused block are collected by the young-generation pass in the loop's
    # slack (and only there): without it they would pile up for the whole run.
    class Node:
        pass

    with GcPaused() as p:
        for _ in range(5):
            for _ in range(GcPaused.GEN0_BUDGET):
                a, b = Node(), Node()
                a.b, b.a = b, a  # a cycle: refcounting alone never frees it
            del a, b
            assert not p.collect_in_slack(slack_s=0.1e-3, min_slack_s=0.5e-3)  # no time to spare: none
            t0 = time.perf_counter()
            assert p.collect_in_slack(slack_s=0.9e-3, min_slack_s=0.5e-3)
            # Bounded: one gen-0 pass over ~2 800 young objects. 5 ms is a loaded-host bound, not a target.
            assert time.perf_counter() - t0 < 5e-3
        assert p.slack_collections == 5 and p.slack_found >= 5 * 2 * GcPaused.GEN0_BUDGET
        assert not p.collect_in_slack(slack_s=1.0, min_slack_s=0.5e-3)  # budget not reached: no pass


def test_realtime_is_the_default_and_no_realtime_turns_it_off(tmp_path):
    # The documented recipe (no flag) tries SCHED_FIFO 70; --no-realtime stays SCHED_OTHER, no line.
    from pmilc_tools.rig_emulator import build_parser
    assert build_parser().parse_args(["--can", "virtual:x"]).realtime is True
    assert build_parser().parse_args(["--can", "virtual:x", "--no-realtime"]).realtime is False
