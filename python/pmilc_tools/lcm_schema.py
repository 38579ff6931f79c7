"""JSON Schemas of the project's LCM types, generated from the .lcm files themselves
(src/telemetry/lcmtypes, src/hw/lcmtypes): one object per struct, a property per field with the
field's comment (units) as its description; fixed and variable arrays as JSON arrays, nested
LCM types as nested objects, int64 as integer, double as number (null for NaN/±inf, which JSON
cannot carry). Used by pmilc-export (MCAP for Foxglove / PlotJuggler)."""

from __future__ import annotations

import re
from pathlib import Path

from .lcm_types import CHECKOUT

LCM_DIRS = (CHECKOUT / "src" / "telemetry" / "lcmtypes", CHECKOUT / "src" / "hw" / "lcmtypes")
_PRIMITIVE = {"int8_t": "integer", "int16_t": "integer", "int32_t": "integer", "int64_t": "integer",
              "byte": "integer", "float": "number", "double": "number", "boolean": "boolean", "string": "string"}
_FIELD = re.compile(r"^\s*([A-Za-z_][\w.]*)\s+([A-Za-z_]\w*)((?:\s*\[[^\]]+\])*)\s*;\s*(?://\s*(.*))?$")


class LcmStruct:
    def __init__(self, package: str, name: str, comment: str):
        self.package, self.name, self.comment = package, name, comment
        self.fields: list[tuple[str, str, int, str]] = []  # (type, name, array depth, comment)

    @property
    def full_name(self) -> str:
        return f"{self.package}.{self.name}"


def parse_lcm(text: str) -> list[LcmStruct]:
    """The structs of one .lcm file (package, fields with their trailing // comments; consts skipped)."""
    package, out, cur, lead = "", [], None, []
    for line in text.splitlines():
        s = line.strip()
        if m := re.match(r"package\s+(\w+)\s*;", s):
            package = m.group(1)
        elif m := re.match(r"struct\s+(\w+)", s):
            cur = LcmStruct(package, m.group(1), " ".join(lead))
            out.append(cur)
        elif s.startswith("//") and cur is None:
            lead.append(s.lstrip("/ ").strip())
        elif s == "}":
            cur = None
        elif cur is not None and not s.startswith("const") and (m := _FIELD.match(line)):
            cur.fields.append((m.group(1), m.group(2), m.group(3).count("["), (m.group(4) or "").strip()))
    return out


def load_structs(dirs=LCM_DIRS) -> dict[str, LcmStruct]:
    structs = {}
    for d in dirs:
        for f in sorted(Path(d).glob("*.lcm")):
            for st in parse_lcm(f.read_text()):
                structs[st.full_name] = st
    return structs


def json_schema(full_name: str, structs: dict[str, LcmStruct]) -> dict:
    st = structs[full_name]

    def field_schema(typ: str, depth: int, comment: str) -> dict:
        if typ in _PRIMITIVE:
            base = {"type": _PRIMITIVE[typ]} if _PRIMITIVE[typ] != "number" else {"type": ["number", "null"]}
        else:
            nested = typ if "." in typ else f"{st.package}.{typ}"
            base = {k: v for k, v in json_schema(nested, structs).items() if k != "$schema"}
        for _ in range(depth):
            base = {"type": "array", "items": base}
        if comment:
            base = dict(base, description=comment)
        return base

    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": full_name, "description": st.comment,
            "type": "object", "properties": {n: field_schema(t, d, c) for t, n, d, c in st.fields},
            "required": [n for _, n, _, _ in st.fields]}
