"""Independent reader of the learning-memory state file, format version 1
(src/persistence/state_file_format.md), for the fault campaign: every integrity check
of the C++ loader in its order (magic, version, header size, lengths, checksum), so a
test can say "this file loads" without the daemon, and compare the payload bit for bit
with the PMILC_BUFFERS message of the same trial.
"""
import struct

MAGIC = b"PMILCST\0"
HEADER = 80
FNV_OFFSET, FNV_PRIME, MASK = 0xCBF29CE484222325, 0x100000001B3, (1 << 64) - 1


class StateError(Exception):
    pass


def fnv1a64(chunks):
    h = FNV_OFFSET
    for c in chunks:
        for b in c:
            h = ((h ^ b) * FNV_PRIME) & MASK
    return h


def load(path):
    """-> dict(N, C, dt, kind, settings_hash, trial, data=[[ch0 k0..kN-1], …]); raises StateError."""
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) == 0:
        raise StateError("zero_length")
    if len(raw) < HEADER:
        raise StateError("truncated header")
    if raw[:8] != MAGIC:
        raise StateError("bad_magic")
    version, header_bytes = struct.unpack_from("<II", raw, 8)
    if version != 1:
        raise StateError(f"bad_version {version}")
    n, c, dt, kind, _res, shash, trial, payload, checksum = struct.unpack_from("<QQdIIQQQQ", raw, 16)
    if header_bytes != HEADER or n * c > 64 * 1024 * 1024 or payload != n * c * 8:
        raise StateError("bad_length")
    if len(raw) < HEADER + payload:
        raise StateError("truncated payload")
    if len(raw) > HEADER + payload:
        raise StateError("bad_length (trailing bytes)")
    body = raw[HEADER:]
    if fnv1a64([raw[:72], body]) != checksum:
        raise StateError("checksum")
    values = struct.unpack(f"<{n * c}d", body)
    data = [list(values[ch * n:(ch + 1) * n]) for ch in range(c)]
    return {"N": n, "C": c, "dt": dt, "kind": kind, "settings_hash": shash, "trial": trial, "data": data}
