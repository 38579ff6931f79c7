"""python-can plugin "pmilc_unix": struct can_frame over AF_UNIX SOCK_SEQPACKET, between processes."""

from __future__ import annotations

import socket
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import can
import pytest

from pmilc_tools.can_unix import CAN_FRAME, pack_frame, unpack_frame
from pmilc_tools.io_codec import SENSOR, IoCodec, SequenceTracker

# The rig side, in its own process: decodes setpoints with the DBC codec, answers with a sensor frame
# echoing the setpoint's SEQ and raw value; echoes any other frame unchanged; stops on ID 0x7FF.
NODE = textwrap.dedent("""
    import sys, can
    from pmilc_tools.io_codec import IoCodec, FrameError
    codec = IoCodec()
    bus = can.Bus(interface="pmilc_unix", channel=sys.argv[1], listen=True)
    print("ready", flush=True)
    seq = 0
    while True:
        msg = bus.recv(timeout=20)
        if msg is None or msg.arbitration_id == 0x7FF:
            break
        try:
            d = codec.decode(msg.arbitration_id, msg.data)
        except FrameError:
            bus.send(msg)
            continue
        _, data = codec.encode("SENSOR", {"POSITION_ADC": d.raw["SETPOINT_V"], "PRESSURE_ADC": 0,
            "PRESSURE_VALID": 0, "ADC_FAULT": 0, "VALVE_FAULT": 0, "SETPOINT_REJECTED": 0,
            "VALVE_ENABLED": d.raw["ENABLE"], "SETPOINT_SEQ_ECHO": d.raw["SEQ"], "SEQ": seq})
        seq = (seq + 1) % 256
        bus.send(can.Message(arbitration_id=0x101, is_extended_id=False, data=data))
    bus.shutdown()
""")


def test_plugin_registered_through_entry_point():
    assert "pmilc_unix" in can.VALID_INTERFACES, "editable install missing: pip install -e python"


def test_struct_can_frame_layout_by_hand():
    msg = can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01\x02\x03")
    raw = pack_frame(msg)
    assert len(raw) == 16 == CAN_FRAME.size
    assert raw == struct.pack("=I", 0x123) + b"\x03\0\0\0" + b"\x01\x02\x03" + b"\0" * 5
    ext = pack_frame(can.Message(arbitration_id=0x1ABCDEF0, is_extended_id=True, is_remote_frame=True, dlc=4))
    assert struct.unpack("=I", ext[:4])[0] == 0x1ABCDEF0 | 0x80000000 | 0x40000000
    back = unpack_frame(ext)
    assert back.is_extended_id and back.is_remote_frame and back.arbitration_id == 0x1ABCDEF0 and back.dlc == 4
    with pytest.raises(can.CanOperationError):
        pack_frame(can.Message(arbitration_id=0x800, is_extended_id=False))  # 12 bits: not an 11-bit ID
    with pytest.raises(ValueError):
        unpack_frame(b"\0" * 15)


def test_two_processes_exchange_frames(tmp_path: Path):
    path = str(tmp_path / "rig.sock")
    node = subprocess.Popen([sys.executable, "-c", NODE, path], stdout=subprocess.PIPE, text=True)
    try:
        assert node.stdout.readline().strip() == "ready"
        codec = IoCodec()
        tracker = SequenceTracker()
        with can.Bus(interface="pmilc_unix", channel=path) as bus:
            for i in range(200):
                raw_V = (i * 53) % 10001
                _, data = codec.encode_setpoint(raw_V / 1000, i % 2 == 1, i % 256)
                bus.send(can.Message(arbitration_id=0x100, is_extended_id=False, data=data))
                reply = bus.recv(timeout=5)
                assert reply is not None, f"no reply to setpoint {i}"
                d = codec.decode(reply.arbitration_id, reply.data, tracker)  # sensor SEQ must be in order
                assert d.name == SENSOR
                assert d.raw["POSITION_ADC"] == raw_V and d.raw["SETPOINT_SEQ_ECHO"] == i % 256
                assert d.raw["VALVE_ENABLED"] == i % 2
            # A non-protocol extended frame comes back bit for bit.
            ext = can.Message(arbitration_id=0x18FF00AA, is_extended_id=True, data=b"\xde\xad\xbe\xef\0\1\2\3")
            bus.send(ext)
            back = bus.recv(timeout=5)
            assert back is not None and back.is_extended_id and back.arbitration_id == 0x18FF00AA
            assert bytes(back.data) == bytes(ext.data) and back.dlc == 8
            bus.send(can.Message(arbitration_id=0x7FF, is_extended_id=False))
        assert node.wait(timeout=10) == 0
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
        node.stdout.close()


def test_listener_drops_malformed_link_frames_and_survives_hangup(tmp_path: Path):
    path = str(tmp_path / "l.sock")
    with can.Bus(interface="pmilc_unix", channel=path, listen=True) as bus:
        assert bus.recv(timeout=0.05) is None  # nobody connected yet: a timeout, not an error
        for attempt in range(2):  # second round: a new peer after the first hung up
            peer = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            peer.connect(path)
            peer.send(b"\x01" * 10)  # not a struct can_frame
            peer.send(pack_frame(can.Message(arbitration_id=0x55, is_extended_id=False, data=b"ok")))
            msg = bus.recv(timeout=2)
            assert msg is not None and msg.arbitration_id == 0x55 and bytes(msg.data) == b"ok"
            assert bus.malformed_frames == attempt + 1
            peer.close()
            assert bus.recv(timeout=0.1) is None  # hang-up is noticed, the bus waits for the next peer


def test_connect_to_missing_socket_fails_clearly(tmp_path: Path):
    with pytest.raises(can.CanInitializationError, match="pmilc_unix"):
        can.Bus(interface="pmilc_unix", channel=str(tmp_path / "none.sock"), connect_timeout=0.05)
