"""Shared CAN codec test vectors, generated from docs/pmilc_io.dbc.

    python -m pmilc_tools.can_vectors --out test/vectors/can_frames.json

The C++ codec decodes the same bytes: every "valid" frame must decode to its raw and
physical values (physical = raw · scale + offset, in double), every "malformed" frame
must be rejected with its reason. Frames carrying "prev_seq" are checked against a
sequence tracker whose last accepted SEQ for that message is prev_seq. Every "sequences"
case feeds its frames in order to one fresh tracker: each frame's verdict (a reason, or
"none" with seq_missed and seq_restart) must come out the same in both codecs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pmilc_tools.io_codec import (NODE_HEARTBEAT, REASONS, RETIRED_REASONS, SENSOR, SEQ_REORDER_DEPTH, SEQ_RESTART_RUN,
                                  VALVE_SETPOINT, FrameError, IoCodec, SequenceTracker, crc8_sae_j1850)

FORMAT = "pmilc-can-vectors/1"


def _with_crc(body: bytes) -> bytes:
    """Bytes 0..6 plus the correct CRC in byte 7."""
    assert len(body) == 7
    return body + bytes([crc8_sae_j1850(body)])


def _raw_frame(word: int) -> bytes:
    """Bytes 0..6 from a little-endian integer, with a correct CRC."""
    return _with_crc(word.to_bytes(7, "little"))


def build_vectors(codec: IoCodec) -> dict:
    sp, sn, hb = (codec.frame_id(n) for n in (VALVE_SETPOINT, SENSOR, NODE_HEARTBEAT))
    valid_inputs: list[tuple[str, str, dict, int | None]] = [
        ("setpoint zero, disabled, seq 0", VALVE_SETPOINT, {"SETPOINT_V": 0.0, "ENABLE": 0, "SEQ": 0}, None),
        ("setpoint one LSB (1 mV)", VALVE_SETPOINT, {"SETPOINT_V": 0.001, "ENABLE": 1, "SEQ": 1}, None),
        ("setpoint mid scale 5 V", VALVE_SETPOINT, {"SETPOINT_V": 5.0, "ENABLE": 1, "SEQ": 128}, None),
        ("setpoint P0 = 1.8 bar -> 3 V", VALVE_SETPOINT, {"SETPOINT_V": 3.0, "ENABLE": 1, "SEQ": 42}, None),
        ("setpoint 9.999 V", VALVE_SETPOINT, {"SETPOINT_V": 9.999, "ENABLE": 1, "SEQ": 254}, None),
        ("setpoint full scale 10 V, seq 255", VALVE_SETPOINT, {"SETPOINT_V": 10.0, "ENABLE": 1, "SEQ": 255}, None),
        ("setpoint seq wraps 255 -> 0", VALVE_SETPOINT, {"SETPOINT_V": 1.234, "ENABLE": 1, "SEQ": 0}, 255),
        ("setpoint seq +1", VALVE_SETPOINT, {"SETPOINT_V": 2.5, "ENABLE": 0, "SEQ": 8}, 7),
    ]
    sensor_zero = {"POSITION_ADC": 0, "PRESSURE_ADC": 0, "PRESSURE_VALID": 0, "ADC_FAULT": 0, "VALVE_FAULT": 0,
                   "SETPOINT_REJECTED": 0, "VALVE_ENABLED": 0, "SETPOINT_SEQ_ECHO": 0, "SEQ": 0}
    valid_inputs.append(("sensor all zero", SENSOR, dict(sensor_zero), None))
    valid_inputs.append(("sensor full scale, every flag set", SENSOR,
                         {k: (65535 if k.endswith("_ADC") else 255 if "SEQ" in k else 1) for k in sensor_zero}, None))
    valid_inputs.append(("sensor typical, no pressure sensor", SENSOR,
                         {**sensor_zero, "POSITION_ADC": 0x1234, "VALVE_ENABLED": 1, "SETPOINT_SEQ_ECHO": 41,
                          "SEQ": 100}, 99))
    valid_inputs.append(("sensor typical, with pressure", SENSOR,
                         {**sensor_zero, "POSITION_ADC": 40000, "PRESSURE_ADC": 21845, "PRESSURE_VALID": 1,
                          "VALVE_ENABLED": 1, "SETPOINT_SEQ_ECHO": 200, "SEQ": 0}, 255))
    for flag in ("PRESSURE_VALID", "ADC_FAULT", "VALVE_FAULT", "SETPOINT_REJECTED", "VALVE_ENABLED"):
        valid_inputs.append((f"sensor only {flag}", SENSOR, {**sensor_zero, flag: 1, "SEQ": 3}, None))
    for state, label in enumerate(("INIT", "READY", "ACTIVE", "FAULT")):
        valid_inputs.append((f"heartbeat {label}", NODE_HEARTBEAT,
                             {"NODE_STATE": state, "UPTIME_MS": 1000 * state + 7, "SEQ": state}, None))
    valid_inputs.append(("heartbeat uptime max", NODE_HEARTBEAT,
                         {"NODE_STATE": 2, "UPTIME_MS": 0xFFFFFFFF, "SEQ": 255}, None))
    valid_inputs.append(("heartbeat uptime 0x01020304 (byte order)", NODE_HEARTBEAT,
                         {"NODE_STATE": 1, "UPTIME_MS": 0x01020304, "SEQ": 9}, 8))

    valid = []
    for name, msg, phys, prev in valid_inputs:
        fid, data = codec.encode(msg, phys)
        dec = codec.decode(fid, data)
        entry = {"name": name, "message": msg, "id": fid, "id_hex": f"0x{fid:03X}", "dlc": len(data),
                 "data": data.hex(), "raw": dec.raw, "physical": dec.physical}
        if prev is not None:
            entry["prev_seq"] = prev
        valid.append(entry)

    good_sp = codec.encode(VALVE_SETPOINT, {"SETPOINT_V": 3.0, "ENABLE": 1, "SEQ": 7})[1]
    good_sn = codec.encode(SENSOR, {**sensor_zero, "POSITION_ADC": 1000, "SEQ": 7})[1]
    good_hb = codec.encode(NODE_HEARTBEAT, {"NODE_STATE": 2, "UPTIME_MS": 5, "SEQ": 7})[1]
    flip0 = bytes([good_sp[0] ^ 0x01]) + good_sp[1:]
    malformed = [
        ("unknown id 0x102", 0x102, good_sp, None, "unknown_id"),
        ("unknown id 0x700", 0x700, good_hb, None, "unknown_id"),
        ("unknown id 0x7FF", 0x7FF, good_sp, None, "unknown_id"),
        ("unknown id checked before DLC", 0x000, b"", None, "unknown_id"),
        ("setpoint DLC 0", sp, b"", None, "wrong_dlc"),
        ("setpoint DLC 7", sp, good_sp[:7], None, "wrong_dlc"),
        ("sensor DLC 4", sn, good_sn[:4], None, "wrong_dlc"),
        ("heartbeat DLC 1", hb, good_hb[:1], None, "wrong_dlc"),
        ("setpoint one bit flipped in byte 0", sp, flip0, None, "bad_checksum"),
        ("setpoint CRC off by one", sp, good_sp[:7] + bytes([(good_sp[7] + 1) & 0xFF]), None, "bad_checksum"),
        ("sensor all-zero bytes (CRC 0 is wrong)", sn, bytes(8), None, "bad_checksum"),
        ("heartbeat SEQ byte corrupted", hb, good_hb[:6] + bytes([good_hb[6] ^ 0x80]) + good_hb[7:], None,
         "bad_checksum"),
        ("checksum checked before reserved bits", sp,
         good_sp[:2] + bytes([good_sp[2] | 0x02]) + good_sp[3:], None, "bad_checksum"),
        ("setpoint reserved bit 17", sp, _raw_frame(3000 | 1 << 16 | 1 << 17 | 7 << 48), None, "reserved_bits_set"),
        ("setpoint reserved bit 47", sp, _raw_frame(3000 | 1 << 16 | 1 << 47 | 7 << 48), None, "reserved_bits_set"),
        ("sensor reserved bit 37", sn, _raw_frame(1000 | 1 << 37 | 7 << 48), None, "reserved_bits_set"),
        ("sensor reserved bit 39", sn, _raw_frame(1000 | 1 << 39 | 7 << 48), None, "reserved_bits_set"),
        ("heartbeat reserved bit 40", hb, _raw_frame(2 | 5 << 8 | 1 << 40 | 7 << 48), None, "reserved_bits_set"),
        ("reserved bits checked before range", sp, _raw_frame(10001 | 1 << 20 | 7 << 48), None,
         "reserved_bits_set"),
        ("setpoint raw 10001 (10.001 V)", sp, _raw_frame(10001 | 1 << 16 | 7 << 48), None, "out_of_range"),
        ("setpoint raw 65535", sp, _raw_frame(65535 | 1 << 16 | 7 << 48), None, "out_of_range"),
        ("heartbeat state 4", hb, _raw_frame(4 | 5 << 8 | 7 << 48), None, "out_of_range"),
        ("heartbeat state 255", hb, _raw_frame(255 | 5 << 8 | 7 << 48), None, "out_of_range"),
        ("range checked before sequence", sp, _raw_frame(10001 | 1 << 16 | 7 << 48), 7, "out_of_range"),
        ("setpoint SEQ repeats", sp, good_sp, 7, "sequence_repeat"),
        ("sensor SEQ repeats", sn, good_sn, 7, "sequence_repeat"),
        ("sensor SEQ one behind (reordered)", sn, good_sn, 8, "sequence_old"),
        ("heartbeat SEQ 16 behind is old", hb, good_hb, 23, "sequence_old"),
    ]
    bad = []
    for name, fid, data, prev, reason in malformed:
        assert reason in REASONS
        entry = {"name": name, "id": fid, "id_hex": f"0x{fid:03X}", "dlc": len(data), "data": data.hex(),
                 "reason": reason}
        if prev is not None:
            entry["prev_seq"] = prev
        bad.append(entry)

    return {
        "format": FORMAT,
        "generated_by": "python -m pmilc_tools.can_vectors --out test/vectors/can_frames.json",
        "dbc": "docs/pmilc_io.dbc",
        "byte_order": "little-endian (Intel) signals; data is the hex of the CAN payload bytes 0..dlc-1",
        "physical": "raw * scale + offset (IEEE double); flags and counts are integers",
        "crc": {"name": "CRC-8/SAE-J1850", "poly": "0x1D", "init": "0xFF", "refin": False, "refout": False,
                "xorout": "0xFF", "check_123456789": "0x4B", "over": "data bytes 0..6", "at": "byte 7"},
        "reasons_in_check_order": list(REASONS),
        "retired_reasons": list(RETIRED_REASONS),
        "sequence": ("per message; prev_seq = last SEQ accepted; d = (SEQ - prev_seq) mod 256: d == 0 -> sequence_repeat "
                     "(tracker unchanged); d == 1 -> in order; 2 <= d <= 128 -> accepted, seq_missed = d - 1; "
                     f"d >= {256 - SEQ_REORDER_DEPTH} -> sequence_old (tracker unchanged), except the {SEQ_RESTART_RUN}th "
                     "consecutive old frame with SEQ +1 each, accepted with seq_restart (tracker resyncs); "
                     f"129 <= d < {256 - SEQ_REORDER_DEPTH} -> accepted with seq_restart at once; no prev_seq -> any SEQ"),
        "seq_reorder_depth": SEQ_REORDER_DEPTH,
        "seq_restart_run": SEQ_RESTART_RUN,
        "messages": {m.name: {"id": m.frame_id, "dlc": m.length,
                              "signals": {s.name: {"start_bit": s.start, "length": s.length, "scale": s.scale,
                                                   "offset": s.offset, "min": s.minimum, "max": s.maximum,
                                                   "unit": s.unit or ""} for s in m.signals}}
                     for m in codec.db.messages},
        "valid": valid,
        "malformed": bad,
        "sequences": _sequence_cases(codec, sensor_zero),
    }


def _sequence_cases(codec: IoCodec, sensor_zero: dict) -> list[dict]:
    """SEQ streams through one tracker; the verdicts are what this codec says (the C++ twin must agree)."""
    swap = [10, 11, 13, 12, 14, 16, 15, 17]  # two swapped pairs: one gap + one old frame each
    streams = [
        ("one swapped pair: gap, old, in order", SENSOR, None, [10, 11, 13, 12, 14]),
        ("sustained pairwise reorder never starves", SENSOR, None, swap + [19, 18, 21, 20, 22]),
        ("frame overtaken by three: old frames never resync", SENSOR, None, [50, 54, 51, 52, 53, 55]),
        ("duplicate then in order", SENSOR, None, [7, 7, 8, 8, 9]),
        ("gap of 128 is ahead, 127 behind is a restart", SENSOR, 0, [128, 1, 129]),
        ("16 behind is old, 17 behind a restart", SENSOR, 100, [84, 83, 84]),
        ("wrap 255 -> 0, gap across the wrap", VALVE_SETPOINT, 254, [255, 0, 3, 2, 4]),
        ("node restart: SEQ from 0 after 100, accepted at once", SENSOR, 100, list(range(0, 3))),
        ("node restart within the reorder depth: SEQ from 0 after 12", SENSOR, 12, list(range(0, SEQ_RESTART_RUN + 2))),
        ("restart run broken by an accepted frame", SENSOR, 12,
         list(range(0, SEQ_RESTART_RUN - 1)) + [13] + list(range(SEQ_RESTART_RUN - 1, SEQ_RESTART_RUN + 1))),
        ("restart run must be consecutive", NODE_HEARTBEAT, 12, [0, 1, 3, 4, 5, 6, 7, 8, 9, 10, 11]),
        ("a duplicate inside a restart run starts the count again", NODE_HEARTBEAT, 12,
         [0, 1, 1, 2, 3, 4, 5, 6, 7, 8, 9]),
    ]
    cases = []
    for name, msg, prev, seqs in streams:
        tracker = SequenceTracker()
        if prev is not None:
            tracker.accept(msg, prev)
        frames = []
        for i, seq in enumerate(seqs):
            phys = {VALVE_SETPOINT: {"SETPOINT_V": 3.0, "ENABLE": 1, "SEQ": seq},
                    SENSOR: {**sensor_zero, "POSITION_ADC": 1000 + i, "SEQ": seq},
                    NODE_HEARTBEAT: {"NODE_STATE": 2, "UPTIME_MS": i, "SEQ": seq}}[msg]
            fid, data = codec.encode(msg, phys)
            try:
                d = codec.decode(fid, data, tracker)
                frames.append({"data": data.hex(), "seq": seq, "verdict": "none", "seq_missed": d.seq_missed,
                               "seq_restart": d.seq_restart})
            except FrameError as e:
                frames.append({"data": data.hex(), "seq": seq, "verdict": e.reason})
        entry = {"name": name, "message": msg, "id": codec.frame_id(msg), "frames": frames}
        if prev is not None:
            entry["prev_seq"] = prev
        cases.append(entry)
    return cases


def render(vectors: dict) -> str:
    return json.dumps(vectors, indent=1) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="pmilc-can-vectors", description="Write the shared CAN codec test vectors.")
    ap.add_argument("--out", required=True, help="output JSON file")
    ap.add_argument("--dbc", help="DBC file (default: docs/pmilc_io.dbc)")
    args = ap.parse_args(argv)
    try:
        codec = IoCodec(args.dbc) if args.dbc else IoCodec()
    except (OSError, ValueError) as e:
        print(f"pmilc-can-vectors: error: {e}", file=sys.stderr)
        return 2
    Path(args.out).write_text(render(build_vectors(codec)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
