"""I/O node CAN codec (docs/pmilc_io.dbc): hand-checked layout, round trip, boundaries,
malformed frames, and the shared vectors in test/vectors/can_frames.json."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from pmilc_tools.can_vectors import build_vectors, render
from pmilc_tools.io_codec import (NODE_HEARTBEAT, REASONS, SENSOR, SEQ_RESTART_RUN, VALVE_SETPOINT, FrameError,
                                  IoCodec, SequenceTracker, crc8_sae_j1850)

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "test" / "vectors" / "can_frames.json"


@pytest.fixture(scope="module")
def codec() -> IoCodec:
    return IoCodec(ROOT / "docs" / "pmilc_io.dbc")


def test_crc8_catalogue_check_value():
    # CRC-8/SAE-J1850 check value from the CRC catalogue (Williams/Cook): "123456789" -> 0x4B.
    assert crc8_sae_j1850(b"123456789") == 0x4B
    assert crc8_sae_j1850(b"") == 0x00  # init 0xFF xor-out 0xFF with no data


def test_ids_and_layout_by_hand(codec: IoCodec):
    assert (codec.frame_id(VALVE_SETPOINT), codec.frame_id(SENSOR), codec.frame_id(NODE_HEARTBEAT)) == (
        0x100, 0x101, 0x701)
    # 3.0 V -> raw 3000 = 0x0BB8, little-endian b8 0b; ENABLE bit 16 -> byte 2 = 0x01; SEQ 42 = 0x2a in byte 6.
    fid, data = codec.encode_setpoint(3.0, True, 42)
    assert fid == 0x100 and data[:7] == bytes.fromhex("b80b010000002a")
    assert data[7] == crc8_sae_j1850(data[:7])
    # UPTIME 0x01020304 at bits 8..39: bytes 1..4 = 04 03 02 01.
    _, hb = codec.encode(NODE_HEARTBEAT, {"NODE_STATE": 3, "UPTIME_MS": 0x01020304, "SEQ": 1})
    assert hb[:7] == bytes.fromhex("03040302010001")
    # Sensor: position 0xABCD, pressure 0x1234, flags PRESSURE_VALID|SETPOINT_REJECTED = bits 32,35 -> 0x09.
    _, sn = codec.encode(SENSOR, {"POSITION_ADC": 0xABCD, "PRESSURE_ADC": 0x1234, "PRESSURE_VALID": 1,
                                  "ADC_FAULT": 0, "VALVE_FAULT": 0, "SETPOINT_REJECTED": 1, "VALVE_ENABLED": 0,
                                  "SETPOINT_SEQ_ECHO": 0x55, "SEQ": 0xFE})
    assert sn[:7] == bytes.fromhex("cdab34120955fe")


def test_random_round_trip(codec: IoCodec):
    rng = random.Random(12345)
    for _ in range(500):
        v = rng.uniform(0.0, 10.0)
        seq = rng.randrange(256)
        fid, data = codec.encode_setpoint(v, rng.random() < 0.5, seq)
        d = codec.decode(fid, data)
        # Quantisation to 1 mV with round-to-nearest: error at most half a step (+ float slack).
        assert abs(d.physical["SETPOINT_V"] - v) <= 0.0005 + 1e-12
        assert d.raw["SEQ"] == seq
        assert codec.encode(VALVE_SETPOINT, {k: d.physical[k] for k in ("SETPOINT_V", "ENABLE", "SEQ")})[1] == data
        sensor = {"POSITION_ADC": rng.randrange(65536), "PRESSURE_ADC": rng.randrange(65536),
                  "SETPOINT_SEQ_ECHO": rng.randrange(256), "SEQ": seq}
        for f in ("PRESSURE_VALID", "ADC_FAULT", "VALVE_FAULT", "SETPOINT_REJECTED", "VALVE_ENABLED"):
            sensor[f] = rng.randrange(2)
        fid, data = codec.encode(SENSOR, sensor)
        assert {k: v for k, v in codec.decode(fid, data).physical.items() if k != "CRC"} == sensor


@pytest.mark.parametrize("value", [10.0006, -0.0006, 11.0, float("nan"), float("inf")])
def test_setpoint_out_of_range_refused_on_encode(codec: IoCodec, value: float):
    with pytest.raises(ValueError):
        codec.encode_setpoint(value, True, 0)


def test_boundaries_accepted(codec: IoCodec):
    # 10.0004 V rounds to the last valid step (raw 10000); 0 and 10 V exactly.
    for v, raw in ((0.0, 0), (10.0, 10000), (10.0004, 10000), (-0.0004, 0)):
        assert codec.decode(*codec.encode_setpoint(v, True, 0)).raw["SETPOINT_V"] == raw
    with pytest.raises(ValueError):
        codec.encode(NODE_HEARTBEAT, {"NODE_STATE": 4, "UPTIME_MS": 0, "SEQ": 0})
    with pytest.raises(ValueError):
        codec.encode_setpoint(1.0, True, 256)
    with pytest.raises(ValueError):
        codec.encode(SENSOR, {"POSITION_ADC": 1})  # missing signals


def test_every_single_bit_flip_rejected(codec: IoCodec):
    """CRC-8 detects every single-bit error: no flipped frame may decode."""
    _, data = codec.encode_setpoint(7.5, True, 99)
    for bit in range(64):
        bad = bytearray(data)
        bad[bit // 8] ^= 1 << (bit % 8)
        with pytest.raises(FrameError) as e:
            codec.decode(0x100, bytes(bad))
        assert e.value.reason == "bad_checksum"


def test_garbage_never_raises_anything_but_frame_error(codec: IoCodec):
    rng = random.Random(7)
    accepted = 0
    for _ in range(5000):
        fid = rng.choice([0x100, 0x101, 0x701, rng.randrange(0x800)])
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(9)))
        try:
            codec.decode(fid, data)
            accepted += 1
        except FrameError:
            pass
    # A random 8-byte payload passes CRC with p = 1/256 and then must have zero reserved bits; acceptance is rare.
    assert accepted < 25


def test_sequence_tracker_semantics(codec: IoCodec):
    t = SequenceTracker()
    for seq in (254, 255, 0, 1):  # wrap is in order
        assert codec.decode(*codec.encode_setpoint(1.0, True, seq), tracker=t).seq_missed == 0
    with pytest.raises(FrameError, match="sequence_repeat"):
        codec.decode(*codec.encode_setpoint(1.0, True, 1), tracker=t)
    assert codec.decode(*codec.encode_setpoint(1.0, True, 5), tracker=t).seq_missed == 3  # gap: accepted
    with pytest.raises(FrameError, match="sequence_old"):  # late frame: dropped, no resync
        codec.decode(*codec.encode_setpoint(1.0, True, 4), tracker=t)
    assert codec.decode(*codec.encode_setpoint(1.0, True, 6), tracker=t).seq_missed == 0  # still at 5
    # Trackers are per message: a sensor SEQ does not interfere.
    codec.decode(*codec.encode(SENSOR, {"POSITION_ADC": 0, "PRESSURE_ADC": 0, "PRESSURE_VALID": 0, "ADC_FAULT": 0,
                                        "VALVE_FAULT": 0, "SETPOINT_REJECTED": 0, "VALVE_ENABLED": 0,
                                        "SETPOINT_SEQ_ECHO": 0, "SEQ": 6}), tracker=t)


def test_random_reordering_never_makes_an_old_sample_newest():
    """Any stream whose frames are displaced by < SEQ_RESTART_RUN positions: accepted SEQs strictly
    increase (unwrapped), and every frame that is the newest so far is accepted."""
    rng = random.Random(3)
    for _ in range(200):
        n = 600
        order = sorted(range(n), key=lambda i: i + rng.uniform(0, 4))  # local shuffles, displacement ≤ 4
        t, newest, best = SequenceTracker(), -1, -1
        for i in order:
            try:
                t.check_and_accept(SENSOR, i % 256)
                assert i > newest, (i, newest)
                newest = i
            except FrameError as e:
                assert e.reason in ("sequence_old",) and i < best, (i, best, e)
            best = max(best, i)
        assert newest == best  # the newest frame always got through


def test_committed_vectors_are_current(codec: IoCodec):
    """test/vectors/can_frames.json must be what the DBC generates now (regenerate with can_vectors)."""
    assert VECTORS.read_text() == render(build_vectors(codec))


def _tracker_for(codec: IoCodec, entry: dict) -> SequenceTracker:
    t = SequenceTracker()
    if "prev_seq" in entry:
        t.accept(codec.db.get_message_by_frame_id(entry["id"]).name, entry["prev_seq"])
    return t


def test_shared_vectors_valid_decode_exactly(codec: IoCodec):
    vec = json.loads(VECTORS.read_text())
    assert len(vec["valid"]) >= 20
    for e in vec["valid"]:
        d = codec.decode(e["id"], bytes.fromhex(e["data"]), _tracker_for(codec, e))
        assert d.name == e["message"] and d.raw == e["raw"] and d.physical == e["physical"], e["name"]
        assert len(bytes.fromhex(e["data"])) == e["dlc"] == 8


def test_shared_vectors_every_malformed_rejected_with_reason(codec: IoCodec):
    vec = json.loads(VECTORS.read_text())
    reasons = {e["reason"] for e in vec["malformed"]}
    # Every reason the codec can return has at least one case; a retired code has none.
    assert reasons == set(vec["reasons_in_check_order"]) - set(vec["retired_reasons"]) == set(REASONS) - {"sequence_gap"}
    for e in vec["malformed"]:
        t = SequenceTracker()
        if "prev_seq" in e:
            t.accept(codec.db.get_message_by_frame_id(e["id"]).name, e["prev_seq"])
        with pytest.raises(FrameError) as err:
            codec.decode(e["id"], bytes.fromhex(e["data"]), t)
        assert err.value.reason == e["reason"], e["name"]


def test_shared_sequence_streams(codec: IoCodec):
    """Each stream through one tracker: the verdicts the C++ test (test_hw_codec) checks too."""
    vec = json.loads(VECTORS.read_text())
    assert vec["seq_restart_run"] == SEQ_RESTART_RUN and len(vec["sequences"]) >= 10
    verdicts = set()
    for case in vec["sequences"]:
        t = SequenceTracker()
        if "prev_seq" in case:
            t.accept(case["message"], case["prev_seq"])
        for i, f in enumerate(case["frames"]):
            where = f"{case['name']} frame {i}"
            try:
                d = codec.decode(case["id"], bytes.fromhex(f["data"]), t)
                got = {"verdict": "none", "seq_missed": d.seq_missed, "seq_restart": d.seq_restart}
            except FrameError as e:
                got = {"verdict": e.reason}
            assert got == {k: v for k, v in f.items() if k not in ("data", "seq")}, where
            verdicts.add("restart" if got.get("seq_restart") else "gap" if got.get("seq_missed") else got["verdict"])
    assert verdicts == {"none", "gap", "restart", "sequence_old", "sequence_repeat"}
