"""pmilc-command: signs and sends one operator command to a running pmilcd (docs/lcm.md "Commands").

A PMILC_COMMAND carries no secret: it carries
    mac = HMAC-SHA256(secret, channel || 0x00 || the encoded message's first 17 bytes)
(the 8-byte type fingerprint, utime, command code), with the daemon's secret (the first line of
its commands.token_file). utime (CLOCK_REALTIME, µs) is the nonce: the daemon accepts it only within
commands.max_age_s of its own clock and above every utime it accepted before, so sniffed bytes
cannot be replayed and a changed utime breaks the MAC.

  pmilc-command --secret-file /etc/pmilc/command.secret reset-trip
  pmilc-command --secret-file S --url 'udpm://239.255.76.67:7667?ttl=0' --repeat 1000 --rate 1000 reset-trip

Exit 0 when sent (the daemon's answer is an event on PMILC_EVENT and a line on its stderr), 2 on
bad input (one line)."""

from __future__ import annotations

import argparse
import hashlib
import hmac
import os
import stat
import sys
import time

from .lcm_types import import_types

COMMANDS = {"reset-trip": 1, "pause-learning": 2, "resume-learning": 3, "save-now": 4}
MIN_SECRET_CHARS = 32  # the daemon's kMinSecretChars (src/daemon/include/pmilc/daemon/command_auth.hpp)


class SecretError(Exception):
    pass


def read_secret(path: str) -> bytes:
    """The first line of a file only its owner can read (the daemon refuses anything else too)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as e:
        raise SecretError(f"{path}: {e.strerror}") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise SecretError(f"{path}: not a regular file")
        if st.st_mode & 0o077:
            raise SecretError(f"{path}: mode {st.st_mode & 0o7777:04o} lets group/others read it; chmod 600 it")
        line = f.read(512).splitlines()[0] if st.st_size else b""
    if len(line) < MIN_SECRET_CHARS:
        raise SecretError(f"{path}: the secret (first line) must have at least {MIN_SECRET_CHARS} characters")
    return line


def signed_command(secret: bytes, channel: str, code: int, utime_us: int) -> bytes:
    """The 49 bytes of one authenticated pmilc_command_t."""
    t = import_types("pmilc_lcm", "pmilc-command").pmilc_command_t()
    t.utime, t.command, t.mac = utime_us, code, b"\0" * 32
    head = t.encode()[:17]
    return head + hmac.new(secret, channel.encode() + b"\0" + head, hashlib.sha256).digest()


class Sender:
    """Signs commands with strictly increasing utimes (the daemon refuses a repeated one)."""

    def __init__(self, secret: bytes, url: str, prefix: str = "PMILC_"):
        import lcm
        self.secret, self.channel, self.lc, self.last = secret, prefix + "COMMAND", lcm.LCM(url), 0

    def message(self, code: int, utime_us: int | None = None) -> bytes:
        if utime_us is None:
            utime_us = max(time.time_ns() // 1000, self.last + 1)
            self.last = utime_us
        return signed_command(self.secret, self.channel, code, utime_us)

    def send(self, code: int, utime_us: int | None = None) -> bytes:
        data = self.message(code, utime_us)
        self.lc.publish(self.channel, data)
        return data


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="pmilc-command", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Protocol and secret rotation: docs/lcm.md (Commands), docs/operations.md.")
    ap.add_argument("command", choices=sorted(COMMANDS), help="what the daemon should do")
    ap.add_argument("--secret-file", required=True, help="the daemon's commands.token_file (mode 0600)")
    ap.add_argument("--url", default="udpm://239.255.76.67:7667?ttl=0", help="LCM URL (the daemon's telemetry.url)")
    ap.add_argument("--prefix", default="PMILC_", help="the daemon's telemetry.channel_prefix")
    ap.add_argument("--repeat", type=int, default=1, help="send this many (each freshly signed)")
    ap.add_argument("--rate", type=float, default=100.0, help="messages per second with --repeat [1/s]")
    a = ap.parse_args(argv)
    if a.repeat < 1 or not a.rate > 0:
        print("pmilc-command: --repeat must be >= 1 and --rate > 0", file=sys.stderr)
        return 2
    try:
        s = Sender(read_secret(a.secret_file), a.url, a.prefix)
    except SecretError as e:
        print(f"pmilc-command: {e}", file=sys.stderr)
        return 2
    except (OSError, RuntimeError, ValueError) as e:  # lcm: a bad URL
        print(f"pmilc-command: --url {a.url}: {e}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    for i in range(a.repeat):
        s.send(COMMANDS[a.command])
        delay = t0 + (i + 1) / a.rate - time.monotonic()
        if delay > 0 and i + 1 < a.repeat:
            time.sleep(delay)
    print(f"pmilc-command: sent {a.repeat} {a.command} on {s.channel}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
