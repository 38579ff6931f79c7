"""pmilc-rig: plays the rig's I/O node (docs/pmilc_io.dbc) so the hardware backend can be
tested end to end without hardware.

It receives VALVE_SETPOINT frames, runs the Python PM plant (pm_plant.py: physical model
(1) with (44), valve range and first-order lag) one node tick at a time, and sends SENSOR
frames at the node rate (position with noise and 16-bit quantisation, optional pressure)
and NODE_HEARTBEAT every 100 ms. Links: python-can with any interface (socketcan on a
real or virtual bus, pmilc_unix for the AF_UNIX seqpacket test link, which the emulator
listens on) or LCM (the pmilc_io LCM types of src/hw/lcmtypes).

Node behaviour (as the DBC comments specify): a setpoint frame is applied while ENABLE = 1;
ENABLE = 0, or no valid setpoint for --watchdog-ms, drives the node's safe setpoint.
Rejected setpoint frames (codec reasons, incl. sequence) set SETPOINT_REJECTED in the next
SENSOR frame. Fault clock: seconds since the first valid setpoint arrived.

Faults (--fault KIND@START[+DURATION][:ARG], repeatable; or on stdin with --stdin-commands,
one "KIND [DURATION] [ARG]" per line, starting at once):
  drop            SENSOR frames are not sent (their SEQ still advances: the host sees a gap)
  corrupt         one bit of SENSOR byte 0 flipped after the CRC (host: bad_checksum;
                  over LCM an out-of-range position instead)
  freeze          the last SENSOR frame is re-sent unchanged (host: sequence_repeat, no new sample)
  delay           SENSOR frames are sent ARG ms late (default 20)
  reorder         consecutive SENSOR frames are sent swapped in pairs
  duplicate       every SENSOR frame is sent twice (host: the copy is a sequence_repeat)
  reject-setpoints  every VALVE_SETPOINT arrives with one bit flipped (as if corrupted on the
                  way to the node): the node rejects it (bad_checksum), sets SETPOINT_REJECTED in
                  the next SENSOR frame and, after --watchdog-ms without a valid one, drives its
                  safe setpoint
  heartbeat-stop  no NODE_HEARTBEAT
  adc-fault       ADC_FAULT = 1;  valve-fault: VALVE_FAULT = 1
The node's own word (issue 19 item 2; the host must notice each):
  valve-disable   the node drives its safe setpoint whatever ENABLE says and honestly reports
                  VALVE_ENABLED = 0 (heartbeat READY)
  echo-stall      setpoints are received but no longer applied: the last one stays on the valve and
                  SETPOINT_SEQ_ECHO stays at its SEQ
  node-init       heartbeats say NODE_STATE = INIT
  seq-skip        SENSOR SEQ advances by ARG (default 50) per frame: a stride no 1 kHz node makes
  restart         the node reboots once at START: uptime from 0, setpoint tracking anew, its SEQs
                  restart ARG (default 100) behind where they were (a real node starts at 0: where
                  that lands relative to the host's last SEQ is chance; ARG makes the test repeatable)
"""

from __future__ import annotations

import argparse
import collections
import math
import random
import select
import signal
import sys
import threading
import time
from dataclasses import dataclass, field

from .lcm_types import import_types
from .link_spec import LinkSpecError, parse_link
from .io_codec import (NODE_HEARTBEAT, SENSOR, VALVE_SETPOINT, FrameError, IoCodec, SequenceTracker,
                       crc8_sae_j1850)
from .pm_plant import PmParams, PmPlant
from .rt_timing import GapStats, GcPaused, enter_realtime

FAULT_KINDS = ("drop", "corrupt", "freeze", "delay", "reorder", "duplicate", "heartbeat-stop", "adc-fault",
               "valve-fault", "reject-setpoints", "valve-disable", "echo-stall", "node-init", "seq-skip", "restart")


@dataclass
class Calibration:
    """The same affine maps as the host (src/hw/include/pmilc/hw/calibration.hpp), defaults equal."""
    position_zero_counts: float = 32768.0
    position_m_per_count: float = 0.1 / 65536.0
    position_direction: int = 1
    pressure_fitted: bool = False
    pressure_zero_counts: float = 0.0
    pressure_Pa_per_count: float = 1.0e6 / 65535.0
    valve_Pa_at_0V: float = 0.0
    valve_Pa_at_10V: float = 6.0e5

    def setpoint_Pa(self, volts: float) -> float:
        return self.valve_Pa_at_0V + (self.valve_Pa_at_10V - self.valve_Pa_at_0V) * volts / 10.0

    def position_counts(self, x1_m: float, noise_counts: float = 0.0) -> int:
        c = self.position_zero_counts + self.position_direction * x1_m / self.position_m_per_count + noise_counts
        return int(min(max(round(c), 0), 65535))  # 16-bit ADC: quantised and saturated

    def pressure_counts(self, P_Pa: float, noise_counts: float = 0.0) -> int:
        c = self.pressure_zero_counts + P_Pa / self.pressure_Pa_per_count + noise_counts
        return int(min(max(round(c), 0), 65535))


@dataclass
class Fault:
    kind: str
    start_s: float
    duration_s: float = math.inf
    arg: float | None = None
    onset_mono_s: float | None = None  # CLOCK_MONOTONIC when first active (the host's clock too)
    done: bool = False                 # restart: performed (once)

    def active(self, t: float | None) -> bool:
        return t is not None and self.start_s <= t < self.start_s + self.duration_s


def parse_fault(text: str) -> Fault:
    """KIND@START[+DURATION][:ARG], e.g. drop@1.0+0.2, delay@2+0.5:20, heartbeat-stop@3."""
    try:
        head, _, arg = text.partition(":")
        kind, _, when = head.partition("@")
        start, _, dur = when.partition("+")
        f = Fault(kind.strip(), float(start), float(dur) if dur else math.inf, float(arg) if arg else None)
    except ValueError:
        raise ValueError(f"--fault {text!r}: expected KIND@START[+DURATION][:ARG]") from None
    if f.kind not in FAULT_KINDS:
        raise ValueError(f"--fault {text!r}: unknown kind {f.kind!r} (one of {', '.join(FAULT_KINDS)})")
    if not (f.start_s >= 0 and f.duration_s > 0):
        raise ValueError(f"--fault {text!r}: need START ≥ 0 and DURATION > 0 [s]")
    return f


@dataclass
class NodeSettings:
    rate_hz: float = 1000.0
    heartbeat_period_s: float = 0.1
    watchdog_s: float = 0.05
    node_safe_Pa: float = 1.8e5        # what the node drives with ENABLE = 0 or on watchdog (P0)
    position_noise_counts: float = 0.0  # standard deviation of the ADC noise [counts]
    pressure_noise_counts: float = 0.0
    seed: int = 1
    calibration: Calibration = field(default_factory=Calibration)


class IoNode:
    """The node's logic, independent of the link: frames in, frames out, one tick at a time."""

    def __init__(self, plant: PmPlant, settings: NodeSettings, faults: list[Fault] | None = None,
                 codec: IoCodec | None = None):
        self.codec = codec or IoCodec()
        self.plant = plant
        self.s = settings
        self.faults = list(faults or [])
        self._lock = threading.Lock()  # faults may be added from the stdin thread
        self.rng = random.Random(settings.seed)
        self.rx = SequenceTracker()
        self.setpoint_V = 0.0
        self.enable = False
        self.last_valid_t: float | None = None
        self.first_setpoint_t: float | None = None
        self.echo = 0
        self.rejected_since_sample = False
        self.seq_sensor = 0
        self.seq_hb = 0
        self.last_sensor: tuple[int, bytes] | None = None
        self.held: tuple[int, bytes] | None = None  # reorder
        self.delayed: collections.deque[tuple[float, tuple[int, bytes]]] = collections.deque()
        self.next_hb_t: float | None = None
        self.boot_t: float | None = None
        self.ticks = 0
        self.stats = collections.Counter()

    # --- faults ---------------------------------------------------------------------------
    def fault_clock(self, now: float) -> float | None:
        return None if self.first_setpoint_t is None else now - self.first_setpoint_t

    def add_fault(self, f: Fault) -> None:
        with self._lock:
            self.faults.append(f)

    def _active(self, kind: str, t: float | None) -> Fault | None:
        with self._lock:
            return next((f for f in self.faults if f.kind == kind and f.active(t)), None)

    # --- input ----------------------------------------------------------------------------
    def on_frame(self, frame_id: int, data: bytes, now: float) -> None:
        if frame_id != self.codec.frame_id(VALVE_SETPOINT):
            return  # our own SENSOR/heartbeat echoed by a bus, or another node's traffic
        if self._active("reject-setpoints", self.fault_clock(now)):
            data = bytes([data[0] ^ 0x01]) + data[1:]  # corrupted on the way: the codec says bad_checksum
        try:
            d = self.codec.decode(frame_id, data, self.rx)
        except FrameError as e:
            self.rejected_since_sample = True
            self.stats[f"rejected_{e.reason}"] += 1
            return
        self.stats["setpoints"] += 1
        if self._active("echo-stall", self.fault_clock(now)):
            self.last_valid_t = now  # alive, but the new setpoint is not applied (nor echoed)
            self.stats["not_applied"] += 1
            return
        self.setpoint_V = float(d.physical["SETPOINT_V"])
        self.enable = bool(d.raw["ENABLE"])
        self.echo = d.raw["SEQ"]
        self.last_valid_t = now
        if self.first_setpoint_t is None:
            self.first_setpoint_t = now

    # --- one node tick --------------------------------------------------------------------
    def commanded_Pa(self, now: float) -> tuple[float, bool]:
        live = self.last_valid_t is not None and now - self.last_valid_t <= self.s.watchdog_s
        if live and self.enable and not self._active("valve-disable", self.fault_clock(now)):
            return self.s.calibration.setpoint_Pa(self.setpoint_V), True
        return self.s.node_safe_Pa, False

    def tick(self, now: float) -> list[tuple[int, bytes]]:
        """Advance the plant one node period and return the frames to send now."""
        if self.boot_t is None:
            self.boot_t = now
            self.next_hb_t = now
        t = self.fault_clock(now)
        with self._lock:
            for f in self.faults:
                if f.onset_mono_s is None and f.active(t):
                    f.onset_mono_s = now
        out: list[tuple[int, bytes]] = []
        if (f := self._active("restart", t)) and not f.done:
            f.done = True  # a reboot: SEQs and uptime from 0, the setpoint tracker forgets the host
            back = int(f.arg if f.arg is not None else 100)
            self.seq_sensor, self.seq_hb = (self.seq_sensor - back) % 256, (self.seq_hb - back) % 256
            self.boot_t = now
            self.rx = SequenceTracker()
            self.stats["restarts"] += 1
        if f := self._active("seq-skip", t):
            self.seq_sensor = (self.seq_sensor + int(f.arg if f.arg is not None else 50) - 1) % 256
        P_cmd, enabled = self.commanded_Pa(now)
        x1, _ = self.plant.step(P_cmd)
        self.ticks += 1
        cal = self.s.calibration
        pos = cal.position_counts(x1, self.rng.gauss(0.0, self.s.position_noise_counts) if self.s.position_noise_counts else 0.0)
        prs = cal.pressure_counts(self.plant.P, self.rng.gauss(0.0, self.s.pressure_noise_counts)
                                  if self.s.pressure_noise_counts else 0.0) if cal.pressure_fitted else 0
        values = {"POSITION_ADC": pos, "PRESSURE_ADC": prs, "PRESSURE_VALID": int(cal.pressure_fitted),
                  "ADC_FAULT": int(self._active("adc-fault", t) is not None),
                  "VALVE_FAULT": int(self._active("valve-fault", t) is not None),
                  "SETPOINT_REJECTED": int(self.rejected_since_sample), "VALVE_ENABLED": int(enabled),
                  "SETPOINT_SEQ_ECHO": self.echo, "SEQ": self.seq_sensor}
        frame = self.codec.encode(SENSOR, values)
        self.seq_sensor = (self.seq_sensor + 1) % 256
        self.rejected_since_sample = False

        if self._active("freeze", t) and self.last_sensor is not None:
            frame = self.last_sensor  # the same bytes again: same SEQ, same reading
        else:
            self.last_sensor = frame
        if self._active("drop", t):
            self.stats["dropped"] += 1
            frame = None
        if frame is not None and self._active("corrupt", t):
            data = bytearray(frame[1])
            data[0] ^= 0x01  # after the CRC was computed: the host sees bad_checksum
            frame = (frame[0], bytes(data))
            self.stats["corrupted"] += 1
        if frame is not None and (f := self._active("delay", t)):
            self.delayed.append((now + (f.arg if f.arg is not None else 20.0) * 1e-3, frame))
            frame = None
        if frame is not None and self._active("reorder", t):
            if self.held is None:
                self.held, frame = frame, None
            else:
                out.append(frame)
                frame, self.held = self.held, None
                self.stats["reordered_pairs"] += 1
        elif self.held is not None:
            out.append(self.held)
            self.held = None
        if frame is not None:
            out.append(frame)
            if self._active("duplicate", t):
                out.append(frame)
                self.stats["duplicated"] += 1
        while self.delayed and self.delayed[0][0] <= now:
            out.append(self.delayed.popleft()[1])

        assert self.next_hb_t is not None and self.boot_t is not None
        if now >= self.next_hb_t:
            self.next_hb_t += self.s.heartbeat_period_s
            if now - self.next_hb_t > self.s.heartbeat_period_s:
                self.next_hb_t = now + self.s.heartbeat_period_s  # we fell behind: do not burst
            if not self._active("heartbeat-stop", t):
                state = 3 if values["ADC_FAULT"] or values["VALVE_FAULT"] else (2 if enabled else 1)
                if self._active("node-init", t):
                    state = 0
                out.append(self.codec.encode(NODE_HEARTBEAT, {
                    "NODE_STATE": state, "UPTIME_MS": int((now - self.boot_t) * 1000) % (1 << 32),
                    "SEQ": self.seq_hb}))
                self.seq_hb = (self.seq_hb + 1) % 256
        return out


# --- links -------------------------------------------------------------------------------------
class CanLink:
    """python-can: "unix:/path" (the AF_UNIX seqpacket test link; listens), "socketcan:vcan0",
    or any python-can "INTERFACE:CHANNEL" (e.g. "virtual:x"); link_spec.py."""

    def __init__(self, spec: str):
        import can

        ls = parse_link(spec, allow_python_can=True)
        if ls.kind == "lcm":
            raise LinkSpecError(f"link {spec!r}: lcm is not a CAN link (use --link lcm)")
        interface = {"unix": "pmilc_unix", "socketcan": "socketcan"}.get(ls.kind, ls.interface)
        kwargs = {"listen": True} if interface == "pmilc_unix" else {}
        self.can = can
        try:
            self.bus = can.Bus(interface=interface, channel=ls.channel, **kwargs)
        except (can.CanError, OSError, ImportError, ValueError) as e:  # unknown interface, no such device, …
            raise LinkSpecError(f"link {spec!r}: {e}") from None
        self.ever_connected = False

    @property
    def peer_present(self) -> bool:
        c = getattr(self.bus, "connected", True)
        self.ever_connected |= c
        return c

    def recv(self, timeout: float):
        msg = self.bus.recv(timeout=timeout)
        if msg is None or msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
            return None
        return msg.arbitration_id, bytes(msg.data)

    def send(self, frame_id: int, data: bytes) -> bool:
        try:
            self.bus.send(self.can.Message(arbitration_id=frame_id, data=data, is_extended_id=False))
            return True
        except self.can.CanOperationError:
            return False  # no host connected yet (unix link), or TX queue full

    def close(self) -> None:
        self.bus.shutdown()


class LcmLink:
    """LCM: setpoints subscribed, SENSOR / NODE_HEARTBEAT published as pmilc_io types."""

    def __init__(self, url: str, setpoint: str, sensor: str, heartbeat: str, codec: IoCodec):
        import lcm
        io = import_types("pmilc_io", "pmilc-rig")
        self.types = (io.pmilc_io_setpoint_t, io.pmilc_io_sensor_t, io.pmilc_io_heartbeat_t)
        self.lc = lcm.LCM(url)
        self.codec = codec
        self.ch_sensor, self.ch_hb = sensor, heartbeat
        self.inbox: collections.deque[tuple[int, bytes]] = collections.deque()
        self.lc.subscribe(setpoint, self._on_setpoint)
        self.ever_connected = True
        self.peer_present = True

    def _on_setpoint(self, _channel, data) -> None:
        m = self.types[0].decode(data)
        sid = self.codec.frame_id(VALVE_SETPOINT)
        mv, seq = m.setpoint_mV, m.seq
        if not (0 <= mv <= 0xFFFF and 0 <= seq <= 255):
            self.inbox.append((sid, b"\xff" * 8))  # unrepresentable: the node rejects it (bad_checksum)
            return
        word = mv | (int(bool(m.enable)) << 16) | (seq << 48)
        raw = bytearray(word.to_bytes(8, "little"))
        raw[7] = crc8_sae_j1850(bytes(raw[:7]))
        self.inbox.append((sid, bytes(raw)))  # out-of-range mV is then rejected by the node's codec

    def recv(self, timeout: float):
        if not self.inbox:
            # select() with the float timeout, not handle_timeout(int ms): below 1 ms that rounded to 0
            # and the node spun through its whole period, which at SCHED_FIFO ran into the kernel's RT
            # throttling (sched_rt_runtime_us 950 000: 50 ms without the CPU every second).
            try:
                ready, _, _ = select.select([self.lc.fileno()], [], [], max(0.0, timeout))
                if ready:
                    self.lc.handle()
            except OSError:
                return None  # the wait was interrupted by a signal (SIGTERM: we are stopping)
        return self.inbox.popleft() if self.inbox else None

    def send(self, frame_id: int, data: bytes) -> bool:
        word = int.from_bytes(data, "little")
        now_us = int(time.monotonic() * 1e6)
        if frame_id == self.codec.frame_id(SENSOR):
            m = self.types[1]()
            m.utime = now_us
            m.position_adc = word & 0xFFFF
            try:
                self.codec.decode(frame_id, data)
            except FrameError:
                m.position_adc = 70000  # a corrupted frame cannot be expressed over LCM: out of range instead
            m.pressure_adc = (word >> 16) & 0xFFFF
            m.pressure_valid, m.adc_fault, m.valve_fault, m.setpoint_rejected, m.valve_enabled = (
                bool(word >> b & 1) for b in (32, 33, 34, 35, 36))
            m.setpoint_seq_echo = (word >> 40) & 0xFF
            m.seq = (word >> 48) & 0xFF
            self.lc.publish(self.ch_sensor, m.encode())
        else:
            m = self.types[2]()
            m.utime = now_us
            m.node_state = word & 0xFF
            m.uptime_ms = (word >> 8) & 0xFFFFFFFF
            m.seq = (word >> 48) & 0xFF
            self.lc.publish(self.ch_hb, m.encode())
        return True

    def close(self) -> None:
        pass


# --- main ----------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="pmilc-rig", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Play the pmilc rig's I/O node (docs/pmilc_io.dbc) with a simulated pneumatic muscle.",
        epilog="Faults" + __doc__.split("Faults", 1)[1] + """
examples:
  pmilc-rig --link unix:/tmp/pmilc-rig.sock       # then: pmilcd --config configs/rig-hw.toml --link unix:/tmp/pmilc-rig.sock
  pmilc-rig --link socketcan:vcan0 --noise-counts 2 --valve-tau-ms 5
  pmilc-rig --link lcm --lcm-url 'udpm://239.255.76.67:7667?ttl=0' --fault heartbeat-stop@3
  pmilc-rig --link unix:/tmp/r.sock --fault drop@1.0+0.2 --fault corrupt@2.0+0.01 --duration 5
""")
    link = p.add_mutually_exclusive_group(required=True)
    link.add_argument("--link", metavar="SPEC", help="unix:/path (listens), socketcan:IF or lcm (pmilcd's syntax)")
    link.add_argument("--can", metavar="INTERFACE:CHANNEL",
                      help="python-can link: unix:/path (or the old pmilc_unix:/path), socketcan:IF, virtual:x, …")
    link.add_argument("--lcm", metavar="URL", help="LCM link on URL (= --link lcm --lcm-url URL; types from the build)")
    p.add_argument("--lcm-url", default="udpm://239.255.76.67:7667?ttl=0", help="URL of --link lcm")
    p.add_argument("--lcm-setpoint-channel", default="PMILC_IO_SETPOINT")
    p.add_argument("--lcm-sensor-channel", default="PMILC_IO_SENSOR")
    p.add_argument("--lcm-heartbeat-channel", default="PMILC_IO_HEARTBEAT")
    p.add_argument("--rate-hz", type=float, default=1000.0, help="SENSOR frame rate = plant step rate (default 1000)")
    p.add_argument("--heartbeat-ms", type=float, default=100.0, help="NODE_HEARTBEAT period (default 100)")
    p.add_argument("--watchdog-ms", type=float, default=50.0, help="no valid setpoint this long → node safe setpoint")
    p.add_argument("--node-safe-pressure", type=float, default=1.8e5, metavar="PA", help="node safe setpoint [Pa] (default P0)")
    p.add_argument("--load-N", type=float, default=49.0, help="load weight [N] (default 49, the paper's)")
    p.add_argument("--valve-tau-ms", type=float, default=0.0, help="first-order valve lag τ [ms] (default 0)")
    p.add_argument("--force-scale", type=float, default=1.0, help="F(P) of (44) × this (slope and offset): a muscle "
                   "that is not the paper's, for identification (issue 15; default 1)")
    p.add_argument("--spring-scale", type=float, default=1.0, help="K(P) of (44) × this, both branches (default 1)")
    p.add_argument("--damping-scale", type=float, default=1.0, help="B(P) of (44) × this, both branches (default 1)")
    p.add_argument("--valve-min", type=float, default=0.0, metavar="PA")
    p.add_argument("--valve-max", type=float, default=6.0e5, metavar="PA")
    p.add_argument("--substeps", type=int, default=10, help="RK4 substeps per node tick (default 10)")
    p.add_argument("--noise-counts", type=float, default=0.0, help="position ADC noise σ [counts]")
    p.add_argument("--pressure-sensor", action="store_true", help="report PRESSURE_ADC (PRESSURE_VALID = 1)")
    p.add_argument("--pressure-noise-counts", type=float, default=0.0)
    p.add_argument("--position-zero-counts", type=float, default=32768.0)
    p.add_argument("--position-m-per-count", type=float, default=0.1 / 65536.0)
    p.add_argument("--position-direction", type=int, choices=(1, -1), default=1)
    p.add_argument("--seed", type=int, default=1, help="noise seed")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@START[+DUR][:ARG]",
                   help="scheduled fault, START/DUR in s after the first valid setpoint (repeatable)")
    p.add_argument("--stdin-commands", action="store_true", help="read 'KIND [DURATION] [ARG]' lines on stdin")
    p.add_argument("--duration", type=float, default=math.inf, help="exit after this many seconds")
    p.add_argument("--exit-when-host-leaves", action="store_true", help="unix link: exit when the host disconnects")
    p.add_argument("--can-log", metavar="FILE", help="write every frame sent and received (python-can logger: "
                   ".log candump, .asc, .blf, …), any link")
    p.add_argument("--quiet", action="store_true")
    t = p.add_argument_group("timing (the host trips sensor-stale on a SENSOR gap > its stale_after_s)")
    t.add_argument("--realtime", action=argparse.BooleanOptionalAction, default=True,
                   help="SCHED_FIFO --rt-priority and locked memory, on by default: a node keeps its period "
                        "(one line says so when not permitted; --no-realtime: SCHED_OTHER)")
    t.add_argument("--rt-priority", type=int, default=70, metavar="1-99",
                   help="SCHED_FIFO priority for --realtime (default 70: above pmilcd's I/O threads, below its loop's 80)")
    t.add_argument("--gap-stats", nargs="?", const="-", metavar="FILE",
                   help="at exit, print the SENSOR gap distribution (p50/p99/p99.9/max); as JSON to FILE if given")
    t.add_argument("--gap-limit-ms", type=float, default=1.25,
                   help="gaps above this are counted (default 1.25 = a quarter of rig-hw.toml's 5 ms stale window)")
    return p


def make_node(a: argparse.Namespace) -> IoNode:
    d = PmParams()
    scaled = lambda ab, c: (ab[0] * c, ab[1] * c)  # noqa: E731 — (slope, offset) × c
    params = PmParams(mass_kg=a.load_N / 9.81, valve_min_Pa=a.valve_min, valve_max_Pa=a.valve_max,
                      valve_tau_s=a.valve_tau_ms * 1e-3, F=scaled(d.F, a.force_scale),
                      K_low=scaled(d.K_low, a.spring_scale), K_high=scaled(d.K_high, a.spring_scale),
                      B_inflation=scaled(d.B_inflation, a.damping_scale), B_deflation=scaled(d.B_deflation, a.damping_scale))
    plant = PmPlant(params, dt_s=1.0 / a.rate_hz, substeps=a.substeps)
    cal = Calibration(position_zero_counts=a.position_zero_counts, position_m_per_count=a.position_m_per_count,
                      position_direction=a.position_direction, pressure_fitted=a.pressure_sensor)
    s = NodeSettings(rate_hz=a.rate_hz, heartbeat_period_s=a.heartbeat_ms * 1e-3, watchdog_s=a.watchdog_ms * 1e-3,
                     node_safe_Pa=a.node_safe_pressure, position_noise_counts=a.noise_counts,
                     pressure_noise_counts=a.pressure_noise_counts, seed=a.seed, calibration=cal)
    return IoNode(plant, s, [parse_fault(f) for f in a.fault])


class CaptureLink:
    """--can-log FILE: every frame the node sends and receives, written by python-can's can.Logger
    (format by extension: .log candump, .asc Vector, .blf, .csv, …), whatever the link."""

    def __init__(self, link, path: str, channel: str):
        import can

        self.link, self.can, self.channel = link, can, channel
        try:
            self.logger = can.Logger(path)
        except (ValueError, OSError) as e:
            link.close()
            raise LinkSpecError(f"--can-log {path!r}: {e}") from None

    def __getattr__(self, name):  # peer_present, ever_connected: the link's
        return getattr(self.link, name)

    def _log(self, frame_id: int, data: bytes, rx: bool) -> None:
        self.logger(self.can.Message(timestamp=time.time(), arbitration_id=frame_id, data=data, is_extended_id=False,
                                     is_rx=rx, channel=self.channel))

    def recv(self, timeout: float):
        got = self.link.recv(timeout)
        if got is not None:
            self._log(got[0], got[1], True)
        return got

    def send(self, frame_id: int, data: bytes) -> bool:
        ok = self.link.send(frame_id, data)
        if ok:
            self._log(frame_id, data, False)
        return ok

    def close(self) -> None:
        self.link.close()
        self.logger.stop()


def open_link(a: argparse.Namespace, codec: IoCodec):
    """--link SPEC / --can SPEC / --lcm URL (+ --can-log FILE) → the link; LinkSpecError (one line) if unusable."""
    if a.link is not None and parse_link(a.link).kind != "lcm":
        link = CanLink(a.link)
    elif a.can is not None:
        link = CanLink(a.can)
    else:
        url = a.lcm if a.lcm is not None else a.lcm_url
        link = LcmLink(url, a.lcm_setpoint_channel, a.lcm_sensor_channel, a.lcm_heartbeat_channel, codec)
    if not a.can_log:
        return link
    spec = a.link or a.can or "lcm"
    ls = parse_link(spec, allow_python_can=True)
    channel = ls.channel if ls.kind == "socketcan" else {"unix": "unix0", "lcm": "lcm0"}.get(ls.kind, "can0")
    return CaptureLink(link, a.can_log, channel)


def _stdin_commands(node: IoNode) -> None:
    for line in sys.stdin:
        parts = line.split()
        if not parts:
            continue
        try:
            now = node.fault_clock(time.monotonic()) or 0.0
            f = Fault(parts[0], now, float(parts[1]) if len(parts) > 1 else math.inf,
                      float(parts[2]) if len(parts) > 2 else None)
            if f.kind not in FAULT_KINDS:
                raise ValueError(f"unknown fault {f.kind!r} (one of {', '.join(FAULT_KINDS)})")
            node.add_fault(f)
            print(f"pmilc-rig: fault {f.kind} from t={now:.3f} s for {f.duration_s} s", file=sys.stderr)
        except ValueError as e:
            print(f"pmilc-rig: {e}", file=sys.stderr)


def run(a: argparse.Namespace) -> int:
    stop = threading.Event()  # SIGTERM: leave the loop at the next tick and shut the link down cleanly
    signal.signal(signal.SIGTERM, lambda _signum, _frame: stop.set())
    node = make_node(a)
    link = open_link(a, node.codec)
    if a.stdin_commands:
        threading.Thread(target=_stdin_commands, args=(node,), daemon=True).start()
    if not a.quiet:
        print(f"pmilc-rig: node on {a.link or a.can or a.lcm} at {a.rate_hz:g} Hz", file=sys.stderr, flush=True)
    if a.realtime:
        enter_realtime(a.rt_priority, quiet=a.quiet)
    gaps = GapStats(a.gap_limit_ms * 1e-3)
    sensor_id = node.codec.frame_id(SENSOR)
    period = 1.0 / a.rate_hz
    t_start = time.monotonic()
    next_t = t_start  # absolute deadlines: next_t advances by exactly one period per tick
    try:
        with GcPaused() as gc_paused:
            _node_loop(a, node, link, stop, gaps, sensor_id, period, t_start, next_t, gc_paused)
    except KeyboardInterrupt:
        pass
    finally:
        link.close()
    if not a.quiet:
        print(f"pmilc-rig: {node.ticks} ticks, {dict(node.stats)}", file=sys.stderr)
        for f in node.faults:
            if f.onset_mono_s is not None:
                print(f"pmilc-rig: fault {f.kind} began at monotonic {f.onset_mono_s:.6f} s", file=sys.stderr)
    if a.gap_stats:
        gaps.report(a.gap_stats)
        if gc_paused.slack_collections:
            print(f"pmilc-rig: {gc_paused.slack_collections} young-generation collections between ticks "
                  f"({gc_paused.slack_found} objects in cycles)", file=sys.stderr)
        if gc_paused.cycles_found:
            print(f"pmilc-rig: the collector found {gc_paused.cycles_found} objects in cycles after the run",
                  file=sys.stderr)
    return 0


def _node_loop(a, node, link, stop, gaps, sensor_id, period, t_start, next_t, gc_paused) -> None:
    """The node's periodic loop: setpoints taken in until the next deadline, then one node tick."""
    while time.monotonic() - t_start < a.duration and not stop.is_set():
        # Take in setpoints until the next node tick is due.
        while True:
            remaining = next_t - time.monotonic()
            got = link.recv(max(0.0, remaining))
            if got is not None:
                node.on_frame(got[0], got[1], time.monotonic())
            elif remaining <= 0:
                break
        now = time.monotonic()
        present = link.peer_present
        if a.exit_when_host_leaves and link.ever_connected and not present:
            break
        for frame_id, data in node.tick(now):
            if present:
                sent = link.send(frame_id, data)
                node.stats["sent" if sent else "send_failed"] += 1
                if sent and frame_id == sensor_id:
                    gaps.event(time.monotonic())
        next_t += period
        if now - next_t > 50 * period:  # we were descheduled: restart the schedule, do not burst
            next_t = now + period
        # The collector (paused) gets its bounded turn here, after the SENSOR frame went out, and only
        # with half a period to spare: never between a deadline and its frame.
        gc_paused.collect_in_slack(next_t - time.monotonic(), 0.5 * period)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    a = parser.parse_args(argv)
    if not 1 <= a.rt_priority <= 99:
        parser.error(f"--rt-priority {a.rt_priority}: SCHED_FIFO priorities are 1-99")
    try:
        return run(a)
    except ValueError as e:  # a bad link spec or --fault: one line, exit 2 (argparse's own errors too)
        print(f"pmilc-rig: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
