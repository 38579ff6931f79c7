"""pmilc-export LOG --mcap OUT.mcap: a pmilcd LCM log as MCAP, for Foxglove or PlotJuggler.

Every event whose fingerprint is one of the project's LCM types (pmilc_lcm, pmilc_io) becomes a
JSON message on a channel of the same name, with a JSON Schema generated from the .lcm file
(lcm_schema.py: field comments = units). Log time = the message's utime (Unix epoch since log
format 3; lcm-logger's receive time for a message without one), publish time = lcm-logger's
receive time. Events of other types (LCM_SELF_TEST, other programs) are counted and skipped.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .lcm_schema import json_schema, load_structs
from .lcm_types import import_types

TYPES = {"pmilc_lcm": ("pmilc_state_t", "pmilc_trial_t", "pmilc_event_t", "pmilc_buffers_t", "pmilc_config_t",
                       "pmilc_command_t"),
         "pmilc_io": ("pmilc_io_setpoint_t", "pmilc_io_sensor_t", "pmilc_io_heartbeat_t")}


def to_json(v):
    """A decoded LCM message (or field) as JSON-able data; NaN/±inf → None (JSON has no such numbers)."""
    if hasattr(v, "__slots__"):
        return {k: to_json(getattr(v, k)) for k in v.__slots__}
    if isinstance(v, (list, tuple)):
        return [to_json(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, bytes):
        return list(v)
    return v


def classes_by_fingerprint() -> dict[bytes, type]:
    out = {}
    for pkg, names in TYPES.items():
        mod = import_types(pkg, "pmilc-export")
        for n in names:
            c = getattr(mod, n)
            out[c._get_packed_fingerprint()] = c
    return out


def export(log: str, out: str) -> dict:
    """→ {"messages": {channel: count}, "skipped": n}. Raises OSError/ValueError with one line."""
    import lcm
    from mcap.writer import Writer

    by_fp = classes_by_fingerprint()
    structs = load_structs()
    counts: dict[str, int] = {}
    skipped = 0
    schemas: dict[type, int] = {}
    channels: dict[tuple[str, type], int] = {}
    try:
        events = lcm.EventLog(log, "r")
    except (IOError, OSError) as e:
        raise OSError(f"{log}: cannot open as an LCM log ({e})") from None
    with open(out, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="pmilc-export")
        try:
            for ev in events:
                c = by_fp.get(bytes(ev.data[:8]))
                if c is None:
                    skipped += 1
                    continue
                try:
                    m = c.decode(ev.data)
                except ValueError:
                    skipped += 1
                    continue
                if c not in schemas:
                    name = f"{c.__module__.split('.')[0]}.{c.__name__}"
                    schemas[c] = w.register_schema(name=name, encoding="jsonschema",
                                                   data=json.dumps(json_schema(name, structs)).encode())
                key = (ev.channel, c)
                if key not in channels:
                    channels[key] = w.register_channel(topic=ev.channel, message_encoding="json", schema_id=schemas[c])
                n = counts.get(ev.channel, 0)
                t_ns = int(getattr(m, "utime", 0) or ev.timestamp) * 1000
                w.add_message(channel_id=channels[key], log_time=t_ns, publish_time=ev.timestamp * 1000,
                              sequence=n % (1 << 32), data=json.dumps(to_json(m), allow_nan=False).encode())
                counts[ev.channel] = n + 1
        except (IOError, OSError, ValueError) as e:
            print(f"pmilc-export: {log}: read stopped ({e}); a truncated last event is ignored", file=sys.stderr)
        w.finish()
    return {"messages": counts, "skipped": skipped}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="pmilc-export", description=__doc__.splitlines()[0])
    ap.add_argument("log", help="LCM log (lcm-logger, scripts/lcm-record.sh)")
    ap.add_argument("--mcap", required=True, metavar="OUT.mcap", help="write MCAP (JSON messages + JSON Schemas)")
    a = ap.parse_args(argv)
    try:
        r = export(a.log, a.mcap)
    except (OSError, ValueError) as e:
        print(f"pmilc-export: {e}", file=sys.stderr)
        return 2
    if not r["messages"]:
        print(f"pmilc-export: {a.log}: no message of a pmilc LCM type ({r['skipped']} of other types or versions: "
              f"an older pmilcd's log is read by that version's tools)", file=sys.stderr)
        return 2
    total = sum(r["messages"].values())
    print(f"pmilc-export: {a.mcap}: {total} messages on {len(r['messages'])} channels "
          f"({', '.join(f'{c} {n}' for c, n in sorted(r['messages'].items()))}); {r['skipped']} skipped", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
