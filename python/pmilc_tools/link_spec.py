"""The one link syntax of pmilcd ([backend.hw] link, --link) and pmilc-rig (--link, --can):
"unix:<path>" (AF_UNIX seqpacket, pmilc-rig listens), "socketcan:<ifname>" or "lcm".
Mirrors hw::link_problem (src/hw/hw_settings.cpp). pmilc-rig's --can also takes any python-can
"INTERFACE:CHANNEL" (e.g. virtual:x) and the old spelling "pmilc_unix:<path>"."""

from __future__ import annotations

from dataclasses import dataclass


class LinkSpecError(ValueError):
    """A spec that is not one of the forms above (one line)."""


@dataclass(frozen=True)
class LinkSpec:
    kind: str      # "unix" | "socketcan" | "lcm" | "python-can" (another python-can interface)
    channel: str   # the path, interface name, python-can channel; "" for lcm
    interface: str = ""  # python-can interface name (kind "python-can")


def parse_link(spec: str, *, allow_python_can: bool = False) -> LinkSpec:
    head, sep, rest = spec.partition(":")
    if spec == "lcm":
        return LinkSpec("lcm", "")
    if sep and rest and head in ("unix", "pmilc_unix"):
        return LinkSpec("unix", rest)
    if sep and rest and head == "socketcan":
        return LinkSpec("socketcan", rest)
    if allow_python_can and sep and rest and head.isidentifier():
        return LinkSpec("python-can", rest, head)
    raise LinkSpecError(f"link {spec!r}: expected unix:<path>, socketcan:<ifname> or lcm"
                        + (" (or a python-can INTERFACE:CHANNEL)" if allow_python_can else ""))
