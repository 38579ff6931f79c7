"""Frame codec of the rig's I/O node CAN protocol (docs/pmilc_io.dbc), via cantools.

The DBC is the single source of truth: IDs, layout, scaling, ranges and the
reserved-bit masks all come from it. On top of cantools this module adds what a
DBC cannot say: the CRC-8 byte, reserved bits that must be zero, range checks on
decode, and per-message sequence tracking. Rejection reasons are stable strings
shared with the C++ codec (test/vectors/can_frames.json), checked in this order:
    unknown_id, wrong_dlc, bad_checksum, reserved_bits_set, out_of_range,
    sequence_repeat, sequence_old
(sequence_gap keeps its place in REASONS, the C++ enum's order, but is no rejection since
issue #7: a frame after a gap is accepted, Decoded.seq_missed says how many were skipped.)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import cantools

# The repository's DBC (the package is installed editable from python/); PMILC_DBC overrides.
DEFAULT_DBC = Path(os.environ.get("PMILC_DBC", Path(__file__).resolve().parents[2] / "docs" / "pmilc_io.dbc"))

VALVE_SETPOINT = "VALVE_SETPOINT"
SENSOR = "SENSOR"
NODE_HEARTBEAT = "NODE_HEARTBEAT"

REASONS = ("unknown_id", "wrong_dlc", "bad_checksum", "reserved_bits_set", "out_of_range",
           "sequence_repeat", "sequence_gap", "sequence_old")  # append-only: the C++ Reject codes
RETIRED_REASONS = ("sequence_gap",)  # codes kept for the counters, never raised

# A restart (node reboot: SEQ starts again) is this many consecutive frames behind the last
# accepted one, SEQ +1 each: the last of them is accepted and the tracker resyncs (io_codec.hpp).
SEQ_RESTART_RUN = 8
SEQ_REORDER_DEPTH = 16  # further behind than this: a restart at once, not a late frame (kSeqReorderDepth)

# Bytes 0..6 carry signals; byte 7 is the CRC (see the DBC's file comment).
CRC_BYTE = 7
SEQ_SIGNAL = "SEQ"
CRC_SIGNAL = "CRC"


def crc8_sae_j1850(data: bytes) -> int:
    """CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF (check("123456789") = 0x4B)."""
    crc = 0xFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


class FrameError(ValueError):
    """A frame rejected by the codec; .reason is one of REASONS."""

    def __init__(self, reason: str, detail: str):
        assert reason in REASONS
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class Decoded:
    name: str
    frame_id: int
    physical: dict[str, float | int]  # scaled values (SETPOINT_V in V, counts, flags 0/1 …)
    raw: dict[str, int]               # integers as on the wire
    seq_missed: int = 0               # with a tracker: frames skipped before this one
    seq_restart: bool = False         # with a tracker: accepted as the end of a restart run


@dataclass(frozen=True)
class SeqVerdict:
    missed: int = 0
    restart: bool = False


@dataclass
class SequenceTracker:
    """Last accepted SEQ per message, as the C++ SequenceTracker. With d = (seq - last) mod 256:

    d == 0        sequence_repeat (duplicate or frozen frame), tracker unchanged;
    d == 1        in order;
    2 <= d <= 128 gap: accepted (it is the newest data), d - 1 frames missed;
    d >= 240      sequence_old (1..SEQ_REORDER_DEPTH behind: a late, reordered frame); the tracker does
                  NOT resync, so an old sample never becomes the newest. SEQ_RESTART_RUN of them in
                  a row, SEQ +1 each, are a node restart: the last one is accepted, tracker resyncs.
    129 <= d < 240 (17..127 behind): a node restart, accepted at once (the tracker resyncs).
    """

    last: dict[str, int] = field(default_factory=dict)
    run: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> (run length, latest SEQ)

    def check_and_accept(self, name: str, seq: int) -> SeqVerdict:
        """Raises FrameError (sequence_repeat, sequence_old) or records seq and returns the verdict."""
        prev = self.last.get(name)
        verdict = SeqVerdict()
        if prev is not None:
            ahead = (seq - prev) % 256
            if ahead == 0:
                raise FrameError("sequence_repeat", f"{name} SEQ {seq} repeats the last accepted one")
            if ahead > 128 and 256 - ahead > SEQ_REORDER_DEPTH:
                verdict = SeqVerdict(restart=True)  # far behind: the node's SEQ started again
            elif ahead > 128:
                n, run_last = self.run.get(name, (0, 0))
                n = n + 1 if n > 0 and seq == (run_last + 1) % 256 else 1
                self.run[name] = (n, seq)
                if n < SEQ_RESTART_RUN:
                    raise FrameError("sequence_old", f"{name} SEQ {seq} is {256 - ahead} behind the last accepted {prev}")
                verdict = SeqVerdict(restart=True)
            else:
                verdict = SeqVerdict(missed=ahead - 1)
        self.accept(name, seq)
        return verdict

    def accept(self, name: str, seq: int) -> None:
        """Record seq as the last accepted one (also: prime a tracker for a test)."""
        self.last[name] = seq
        self.run.pop(name, None)


class IoCodec:
    def __init__(self, dbc_path: str | Path = DEFAULT_DBC):
        if not Path(dbc_path).is_file():
            raise FileNotFoundError(f"{dbc_path}: DBC file not found (set PMILC_DBC)")
        self.db = cantools.database.load_file(str(dbc_path))
        self._by_id = {m.frame_id: m for m in self.db.messages}
        self._reserved: dict[int, int] = {}
        for m in self.db.messages:
            if m.is_extended_frame or m.length != 8:
                raise ValueError(f"{dbc_path}: {m.name}: the protocol uses 11-bit IDs and DLC 8 only")
            used = 0
            for s in m.signals:
                if s.byte_order != "little_endian":
                    raise ValueError(f"{dbc_path}: {m.name}.{s.name}: signals must be little-endian")
                used |= ((1 << s.length) - 1) << s.start
            self._reserved[m.frame_id] = ~used & ((1 << 64) - 1)

    def frame_id(self, name: str) -> int:
        return self.db.get_message_by_name(name).frame_id

    def message(self, name: str):
        return self.db.get_message_by_name(name)

    # --- encode -------------------------------------------------------------------------------
    def encode(self, name: str, physical: dict[str, float | int]) -> tuple[int, bytes]:
        """Encode physical values (CRC filled in; SEQ must be given). Raises ValueError when out of range."""
        m = self.db.get_message_by_name(name)
        values = dict(physical)
        values[CRC_SIGNAL] = 0
        missing = [s.name for s in m.signals if s.name not in values]
        if missing:
            raise ValueError(f"{name}: missing signal(s) {', '.join(missing)}")
        raw = {}
        for s in m.signals:
            v = values[s.name]
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"{name}.{s.name}: {v!r} is not a finite number")
            if s.scale == 1 and not s.offset:
                if v != int(v):
                    raise ValueError(f"{name}.{s.name}: {v} is not an integer")
                r = int(v)
            else:
                r = round((v - s.offset) / s.scale)  # nearest raw step
            lo, hi = self._raw_limits(s)
            if not lo <= r <= hi:
                raise ValueError(f"{name}.{s.name}: {v} outside [{s.minimum}, {s.maximum}] {s.unit or ''}".rstrip())
            raw[s.name] = r
        data = bytearray(m.encode(raw, scaling=False, strict=True))
        data[CRC_BYTE] = crc8_sae_j1850(bytes(data[:CRC_BYTE]))
        return m.frame_id, bytes(data)

    def encode_setpoint(self, setpoint_V: float, enable: bool, seq: int) -> tuple[int, bytes]:
        return self.encode(VALVE_SETPOINT, {"SETPOINT_V": setpoint_V, "ENABLE": int(enable), "SEQ": seq})

    # --- decode -------------------------------------------------------------------------------
    def decode(self, frame_id: int, data: bytes, tracker: SequenceTracker | None = None) -> Decoded:
        """Validate and decode one frame; raises FrameError (never anything else) for a bad frame.

        With a tracker, the SEQ is checked against the last accepted one and, when the frame is
        accepted, recorded (seq_missed/seq_restart say how).
        """
        m = self._by_id.get(frame_id)
        if m is None:
            raise FrameError("unknown_id", f"ID 0x{frame_id:X} is not in the protocol")
        data = bytes(data)
        if len(data) != m.length:
            raise FrameError("wrong_dlc", f"{m.name} needs DLC {m.length}, got {len(data)}")
        crc = crc8_sae_j1850(data[:CRC_BYTE])
        if data[CRC_BYTE] != crc:
            raise FrameError("bad_checksum", f"{m.name} CRC 0x{data[CRC_BYTE]:02X}, computed 0x{crc:02X}")
        word = int.from_bytes(data, "little")
        if word & self._reserved[frame_id]:
            raise FrameError("reserved_bits_set", f"{m.name} reserved bits 0x{word & self._reserved[frame_id]:016X}")
        raw = m.decode(data, decode_choices=False, scaling=False)
        for s in m.signals:
            lo, hi = self._raw_limits(s)
            if not lo <= raw[s.name] <= hi:
                raise FrameError("out_of_range", f"{m.name}.{s.name} raw {raw[s.name]} outside [{lo}, {hi}]")
        verdict = tracker.check_and_accept(m.name, int(raw[SEQ_SIGNAL])) if tracker is not None else SeqVerdict()
        physical = {s.name: (raw[s.name] * s.scale + s.offset if s.scale != 1 or s.offset else int(raw[s.name]))
                    for s in m.signals}
        return Decoded(m.name, frame_id, physical, {k: int(v) for k, v in raw.items()}, verdict.missed, verdict.restart)

    @staticmethod
    def _raw_limits(s) -> tuple[int, int]:
        """The DBC's [min|max] as raw integers (min/max default to the field's full width)."""
        full = (1 << s.length) - 1
        lo = 0 if s.minimum is None else round((s.minimum - s.offset) / s.scale)
        hi = full if s.maximum is None else round((s.maximum - s.offset) / s.scale)
        return max(lo, 0), min(hi, full)
