"""python-can interface "pmilc_unix": a point-to-point CAN link over an AF_UNIX SOCK_SEQPACKET socket.

This machine's kernel has no CAN; this link carries the kernel's `struct can_frame`
(16 bytes, native byte order as on Linux) so that the real read/write/poll path of the
daemon's CAN port and the rig emulator can be tested between processes:

    offset 0  u32 can_id   (bit 31 EFF = 29-bit ID, bit 30 RTR, bit 29 ERR; low bits the ID)
    offset 4  u8  len      (0..8)
    offset 5  3 pad bytes  (__pad, __res0, len8_dlc; sent as 0, ignored on receive)
    offset 8  u8  data[8]  (bytes past len sent as 0)

One side listens (``listen=True``: binds the path, accepts one peer at a time, and accepts
the next after the peer hangs up), the other connects. A listener owns its path (issue 19 item 15):
it holds an flock on ``<path>.lock`` for its life, so a second listener on the same path is refused
with one line naming the holder's PID (it used to unlink the first one's socket and take over), and
at shutdown it unlinks the socket only if the path still is the socket it bound (same inode). Registered through python-can's
"can.interface" entry point group:

    bus = can.Bus(interface="pmilc_unix", channel="/tmp/rig.sock", listen=True)
"""

from __future__ import annotations

import errno
import os
import select
import socket
import struct
import time

import can

CAN_FRAME = struct.Struct("=IB3x8s")  # struct can_frame, 16 bytes
CAN_EFF_FLAG = 0x80000000
CAN_RTR_FLAG = 0x40000000
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF
CAN_SFF_MASK = 0x000007FF


def pack_frame(msg: can.Message) -> bytes:
    if msg.is_fd:
        raise can.CanOperationError("pmilc_unix carries classic CAN frames only (no CAN FD)")
    if msg.dlc > 8 or len(msg.data) > 8:
        raise can.CanOperationError(f"pmilc_unix: DLC {msg.dlc} > 8")
    mask = CAN_EFF_MASK if msg.is_extended_id else CAN_SFF_MASK
    if msg.arbitration_id & ~mask:
        raise can.CanOperationError(f"pmilc_unix: ID 0x{msg.arbitration_id:X} does not fit the ID format")
    can_id = msg.arbitration_id
    if msg.is_extended_id:
        can_id |= CAN_EFF_FLAG
    if msg.is_remote_frame:
        can_id |= CAN_RTR_FLAG
    if msg.is_error_frame:
        can_id |= CAN_ERR_FLAG
    return CAN_FRAME.pack(can_id, msg.dlc, bytes(msg.data).ljust(8, b"\0"))


def unpack_frame(raw: bytes, channel: str | None = None) -> can.Message:
    if len(raw) != CAN_FRAME.size:
        raise ValueError(f"link frame of {len(raw)} bytes, struct can_frame is {CAN_FRAME.size}")
    can_id, length, data = CAN_FRAME.unpack(raw)
    if length > 8:
        raise ValueError(f"link frame with len {length} > 8")
    eff = bool(can_id & CAN_EFF_FLAG)
    return can.Message(
        timestamp=time.time(),
        arbitration_id=can_id & (CAN_EFF_MASK if eff else CAN_SFF_MASK),
        is_extended_id=eff,
        is_remote_frame=bool(can_id & CAN_RTR_FLAG),
        is_error_frame=bool(can_id & CAN_ERR_FLAG),
        dlc=length,
        data=data[:length] if not can_id & CAN_RTR_FLAG else b"",
        channel=channel,
    )


class UnixSeqpacketBus(can.BusABC):
    """python-can bus over one AF_UNIX SOCK_SEQPACKET connection."""

    def __init__(self, channel: str, listen: bool = False, connect_timeout: float = 5.0, **kwargs):
        if not channel:
            raise can.CanInitializationError("pmilc_unix: channel must be a socket path")
        self.channel_info = f"pmilc_unix:{channel}"
        self._path = str(channel)
        self._listen = bool(listen)
        self._listener: socket.socket | None = None
        self._conn: socket.socket | None = None
        self.malformed_frames = 0  # link frames of the wrong size, counted and dropped
        self._lock_fd: int | None = None
        self._bound: tuple[int, int] | None = None  # (st_dev, st_ino) of the socket this listener bound
        try:
            if self._listen:
                self._take_path()
                self._listener = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
                self._listener.bind(self._path)
                st = os.stat(self._path)
                self._bound = (st.st_dev, st.st_ino)
                self._listener.listen(1)
                self._listener.setblocking(False)
            else:
                self._conn = self._connect(connect_timeout)
        except OSError as e:
            raise can.CanInitializationError(f"pmilc_unix: {self._path}: {e.strerror or e}") from None
        super().__init__(channel=channel, **kwargs)

    def _take_path(self) -> None:
        """Listener: lock <path>.lock (held until shutdown or exit), then remove a stale socket left by a
        listener that died; a live listener's path, or anything that is not a socket, is refused."""
        import fcntl
        import stat as st_
        lock = self._path + ".lock"
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise can.CanInitializationError(
                f"pmilc_unix: {self._path} is in use by another listener (PID {holder}, lock {lock}); "
                f"stop it or choose another path") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock_fd = fd
        try:
            mode = os.lstat(self._path).st_mode
        except FileNotFoundError:
            return
        if not st_.S_ISSOCK(mode):
            raise can.CanInitializationError(f"pmilc_unix: {self._path} exists and is not a socket; not removing it")
        os.unlink(self._path)  # a socket whose listener is gone (we hold the lock every listener takes)

    def _connect(self, timeout: float) -> socket.socket:
        """Connect, retrying until the listener exists or the timeout passes."""
        deadline = time.monotonic() + timeout
        while True:
            s = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
            try:
                s.connect(self._path)
                return s
            except (FileNotFoundError, ConnectionRefusedError):
                s.close()
                if time.monotonic() >= deadline:
                    raise
                time.sleep(0.01)

    @property
    def connected(self) -> bool:
        return self._conn is not None

    def _accept(self, timeout: float | None) -> bool:
        """Listener only: wait up to timeout for a peer."""
        if self._conn is not None:
            return True
        if self._listener is None:
            return False
        r, _, _ = select.select([self._listener], [], [], timeout)
        if not r:
            return False
        try:
            self._conn, _ = self._listener.accept()
        except BlockingIOError:
            return False
        self._conn.setblocking(True)
        return True

    def _peer_gone(self) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if not self._listen:
            raise can.CanOperationError("pmilc_unix: peer closed the link")

    def _recv_internal(self, timeout: float | None):
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            remaining = None if deadline is None else max(0.0, deadline - time.monotonic())
            if self._conn is None:
                if not self._accept(remaining):
                    return None, False
                continue
            r, _, _ = select.select([self._conn], [], [], remaining)
            if not r:
                return None, False
            try:
                raw = self._conn.recv(64)  # larger than a frame, so an oversize datagram is seen whole
            except ConnectionResetError:
                raw = b""
            if not raw:
                self._peer_gone()
                continue
            try:
                return unpack_frame(raw, self.channel_info), False
            except ValueError:
                self.malformed_frames += 1
                if deadline is not None and time.monotonic() >= deadline:
                    return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        frame = pack_frame(msg)
        if self._conn is None and not self._accept(timeout if timeout is not None else 0.0):
            raise can.CanOperationError("pmilc_unix: no peer connected")
        assert self._conn is not None
        try:
            if timeout is not None:
                _, w, _ = select.select([], [self._conn], [], timeout)
                if not w:
                    raise can.CanOperationError("pmilc_unix: send timed out")
            self._conn.send(frame)
        except (BrokenPipeError, ConnectionResetError):
            self._peer_gone()
            raise can.CanOperationError("pmilc_unix: peer closed the link") from None
        except OSError as e:
            raise can.CanOperationError(f"pmilc_unix: send failed: {errno.errorcode.get(e.errno, e)}") from None

    def fileno(self) -> int:
        sock = self._conn or self._listener
        return sock.fileno() if sock else -1

    def shutdown(self) -> None:
        super().shutdown()
        for s in (self._conn, self._listener):
            if s is not None:
                s.close()
        self._conn = self._listener = None
        if self._listen and self._bound is not None:
            try:  # only the socket this listener bound: never another's that replaced it
                st = os.lstat(self._path)
                if (st.st_dev, st.st_ino) == self._bound:
                    os.unlink(self._path)
            except OSError:
                pass
            self._bound = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock (the lock file itself stays: harmless, reused)
            self._lock_fd = None
