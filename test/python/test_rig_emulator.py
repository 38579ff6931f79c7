"""pmilc-rig: the node logic (IoNode) frame by frame, the fault injection, and the emulator
process over the pmilc_unix link. Expected values come from the DBC layout, the calibration
formulas and the plant's own step function (independent runs), not from the code under test."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import can
import pytest

from pmilc_tools.io_codec import SENSOR, FrameError, IoCodec, SequenceTracker
from pmilc_tools.pm_plant import PmPlant
from pmilc_tools.rig_emulator import Calibration, Fault, IoNode, NodeSettings, build_parser, parse_fault

CODEC = IoCodec()
SP_ID = CODEC.frame_id("VALVE_SETPOINT")
SENSOR_ID = CODEC.frame_id(SENSOR)
HB_ID = CODEC.frame_id("NODE_HEARTBEAT")


def setpoint(volts: float, enable: bool, seq: int) -> tuple[int, bytes]:
    return CODEC.encode_setpoint(volts, enable, seq)


def sensors(frames):
    return [f for f in frames if f[0] == SENSOR_ID]


def decode(frame):
    return CODEC.decode(*frame)


def make_node(faults=None, **kw) -> IoNode:
    return IoNode(PmPlant(), NodeSettings(**kw), faults)


def test_calibration_matches_the_host_defaults():
    c = Calibration()
    # 655 counts above 32768 at 0.1/65536 m per count (the C++ test uses the same numbers).
    assert c.position_counts(655 * 0.1 / 65536) == 33423
    assert c.position_counts(1.0) == 65535 and c.position_counts(-1.0) == 0  # 16-bit saturation
    assert c.setpoint_Pa(3.0) == pytest.approx(1.8e5, abs=1e-9)  # 3 V of 0–10 V ↔ 0–6e5 Pa


def test_setpoint_drives_the_plant_and_is_echoed():
    node, ref = make_node(), PmPlant()
    t = 0.0
    for k in range(50):
        node.on_frame(*setpoint(4.0, True, k), now=t)
        out = node.tick(t)
        x1, _ = ref.step(2.4e5)  # 4 V → 2.4e5 Pa, the same plant stepped independently
        d = decode(sensors(out)[0])
        assert d.raw["POSITION_ADC"] == Calibration().position_counts(x1)
        assert d.raw["SETPOINT_SEQ_ECHO"] == k and d.raw["VALVE_ENABLED"] == 1 and d.raw["SEQ"] == k % 256
        t += 1e-3
    assert ref.x[0] > 0.0  # 2.4e5 > P0 contracts the muscle


def test_enable_zero_and_watchdog_give_the_node_safe_setpoint():
    node = make_node(watchdog_s=0.01, node_safe_Pa=1.8e5)
    node.on_frame(*setpoint(4.0, False, 0), now=0.0)
    assert node.commanded_Pa(0.0) == (1.8e5, False)
    node.on_frame(*setpoint(4.0, True, 1), now=0.0)
    assert node.commanded_Pa(0.005)[1] is True
    assert node.commanded_Pa(0.011) == (1.8e5, False)  # no setpoint for > 10 ms


def test_rejected_setpoint_is_flagged_in_the_next_sample_only():
    node = make_node()
    node.on_frame(*setpoint(3.0, True, 0), now=0.0)
    fid, data = setpoint(3.0, True, 1)
    node.on_frame(fid, bytes([data[0] ^ 1]) + data[1:], now=0.0)  # bad CRC
    assert decode(sensors(node.tick(0.0))[0]).raw["SETPOINT_REJECTED"] == 1
    assert decode(sensors(node.tick(0.001))[0]).raw["SETPOINT_REJECTED"] == 0
    node.on_frame(*setpoint(3.0, True, 255), now=0.002)  # 1 behind the last accepted (0): sequence_old
    assert decode(sensors(node.tick(0.002))[0]).raw["SETPOINT_REJECTED"] == 1


def run_with(fault: Fault, ticks: int = 20):
    node = make_node([fault])
    node.on_frame(*setpoint(3.0, True, 0), now=0.0)  # starts the fault clock at t = 0
    return [node.tick(k * 1e-3) for k in range(ticks)]


def test_drop_skips_frames_but_advances_seq():
    out = run_with(Fault("drop", 0.005, 0.005))
    counts = [len(sensors(o)) for o in out]
    assert counts[5:10] == [0] * 5 and counts[10] == 1
    tr = SequenceTracker()
    for o in out[:5]:
        CODEC.decode(*sensors(o)[0], tracker=tr)
    d = CODEC.decode(*sensors(out[10])[0], tracker=tr)  # accepted: the newest data, the gap counted
    assert d.raw["SEQ"] == 10 and d.seq_missed == 5


def test_corrupt_gives_bad_checksum():
    out = run_with(Fault("corrupt", 0.005, 0.002))
    with pytest.raises(FrameError) as e:
        decode(sensors(out[5])[0])
    assert e.value.reason == "bad_checksum"
    decode(sensors(out[7])[0])  # clean again


def test_freeze_resends_the_same_bytes():
    out = run_with(Fault("freeze", 0.005, 0.003))
    assert sensors(out[5])[0] == sensors(out[4])[0] == sensors(out[7])[0]
    assert sensors(out[8])[0] != sensors(out[4])[0]


def test_delay_holds_frames_for_arg_ms():
    out = run_with(Fault("delay", 0.005, 0.002, 3.0))
    # Ticks 5 and 6 are held; released 3 ms later, at ticks 8 and 9, after those ticks' own frames.
    assert [len(sensors(o)) for o in out[5:11]] == [0, 0, 1, 2, 2, 1]
    assert [decode(f).raw["SEQ"] for f in sensors(out[8])] == [8, 5]
    assert [decode(f).raw["SEQ"] for f in sensors(out[9])] == [9, 6]


def test_reorder_swaps_pairs():
    out = run_with(Fault("reorder", 0.004, 0.004))
    seqs = [decode(f).raw["SEQ"] for o in out[:10] for f in sensors(o)]
    assert seqs[:8] == [0, 1, 2, 3, 5, 4, 7, 6]
    # Through a host tracker: each swapped pair costs its one late frame (sequence_old), nothing more,
    # and the accepted SEQs only ever go forward.
    tr, accepted, old = SequenceTracker(), [], 0
    for f in (f for o in out[:10] for f in sensors(o)):
        try:
            accepted.append(CODEC.decode(*f, tracker=tr).raw["SEQ"])
        except FrameError as e:
            assert e.reason == "sequence_old", e
            old += 1
    assert old == 2 and accepted == [0, 1, 2, 3, 5, 7, 8, 9]


def test_duplicate_sends_each_frame_twice_and_the_copy_is_a_repeat():
    out = run_with(Fault("duplicate", 0.004, 0.002))
    assert [len(sensors(o)) for o in out[3:7]] == [1, 2, 2, 1]
    tr = SequenceTracker()
    for o in out[:4]:
        CODEC.decode(*sensors(o)[0], tracker=tr)
    first, copy = sensors(out[4])
    assert first == copy and CODEC.decode(*first, tracker=tr).raw["SEQ"] == 4
    with pytest.raises(FrameError) as e:
        CODEC.decode(*copy, tracker=tr)
    assert e.value.reason == "sequence_repeat"
    CODEC.decode(*sensors(out[5])[0], tracker=tr)  # the next frame is in order: no gap


def test_reject_setpoints_flags_every_sample_then_the_watchdog_drives_the_safe_setpoint():
    node = make_node([Fault("reject-setpoints", 0.002, 0.1)], watchdog_s=0.01, node_safe_Pa=1.8e5)
    flags, enabled = [], []
    for k in range(40):
        t = k * 1e-3
        node.on_frame(*setpoint(4.0, True, k), now=t)  # valid frames: the fault corrupts them on arrival
        d = decode(sensors(node.tick(t))[0]).raw
        flags.append(d["SETPOINT_REJECTED"])
        enabled.append(d["VALVE_ENABLED"])
    assert flags[:2] == [0, 0] and all(flags[2:]), flags
    # The last valid setpoint was at t = 1 ms: the node follows it while ≤ 10 ms old, then its safe setpoint.
    assert all(enabled[:12]) and not any(enabled[12:]), enabled
    assert node.commanded_Pa(0.039) == (1.8e5, False)
    assert node.stats["rejected_bad_checksum"] == 38
    assert node.faults[0].onset_mono_s == pytest.approx(0.002)


def test_heartbeat_stop_and_adc_fault():
    node = make_node([Fault("heartbeat-stop", 0.25), Fault("adc-fault", 0.5, 0.001)])
    node.on_frame(*setpoint(3.0, True, 0), now=0.0)
    hb_t = [k * 1e-3 for k in range(1000) if any(f[0] == HB_ID for f in node.tick(k * 1e-3))]
    assert hb_t == pytest.approx([0.0, 0.1, 0.2])  # every 100 ms, none from 0.25 s on
    node2 = make_node([Fault("adc-fault", 0.002, 0.001)])
    node2.on_frame(*setpoint(3.0, True, 0), now=0.0)
    flags = [decode(sensors(node2.tick(k * 1e-3))[0]).raw["ADC_FAULT"] for k in range(4)]
    assert flags == [0, 0, 1, 0]


@pytest.mark.parametrize("text", ["drop", "drop@x", "nosuch@1", "drop@-1", "drop@1+0"])
def test_bad_fault_specs_are_refused(text):
    with pytest.raises(ValueError, match="--fault"):
        parse_fault(text)


def test_fault_spec_fields():
    f = parse_fault("delay@2+0.5:20")
    assert (f.kind, f.start_s, f.duration_s, f.arg) == ("delay", 2.0, 0.5, 20.0)
    assert parse_fault("heartbeat-stop@3").duration_s == math.inf


def test_help_mentions_every_fault_kind():
    text = build_parser().format_help()
    for k in ("drop", "corrupt", "freeze", "delay", "reorder", "duplicate", "heartbeat-stop", "reject-setpoints"):
        assert k in text


def test_emulator_process_over_pmilc_unix(tmp_path):
    path = str(tmp_path / "rig.sock")
    proc = subprocess.Popen([sys.executable, "-m", "pmilc_tools.rig_emulator", "--can", f"pmilc_unix:{path}",
                             "--rate-hz", "500", "--duration", "20", "--exit-when-host-leaves", "--quiet"])
    try:
        bus = can.Bus(interface="pmilc_unix", channel=path, listen=False, connect_timeout=15.0)
        tr, got, seq, t_end = SequenceTracker(), [], 0, time.monotonic() + 10.0
        while len(got) < 100 and time.monotonic() < t_end:
            fid, data = setpoint(4.0, True, seq)
            bus.send(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
            seq = (seq + 1) % 256
            msg = bus.recv(timeout=0.01)
            if msg is not None and msg.arbitration_id == SENSOR_ID:
                got.append(CODEC.decode(msg.arbitration_id, bytes(msg.data), tr))  # a gap is accepted; nothing else may fail
        bus.shutdown()
        assert len(got) >= 100
        assert got[-1].raw["VALVE_ENABLED"] == 1
        assert got[-1].raw["POSITION_ADC"] > 32768  # 4 V = 2.4e5 Pa > P0: the muscle contracts
        assert proc.wait(timeout=10) == 0  # exits when the host hangs up
    finally:
        if proc.poll() is None:
            proc.kill()
