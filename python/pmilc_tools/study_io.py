"""Readers for the study runner's outputs (pmilc-sim --json / --csv).

JSON (one file per controller, issue 3):
    {"scenario": {...}, "controller": "rcilc",
     "iterations": [{"iteration": 1, "max_abs_z1": ..., "max_abs_z1dot": ..., ...}, ...]}
CSV (one file per chosen trial), header row:
    t,k,x1,x2,x_r1,x_r2,z1,z2,u,u_ilc,u_robust,P_cmd,P_applied,theta_hat_1,theta_hat_2
File names: <controller>_trial<N>.csv or <scenario>-<controller>-trial<N>.csv (what pmilc-sim
--csv writes); the controller is recognised from KNOWN_CONTROLLERS and the JSON files' controllers.
Units: t [s], x1/x_r1/z1 [m], x2/x_r2/z2 [m/s], u/u_ilc/u_robust/P_* [Pa].

Every reader raises StudyInputError with a one-line message naming the file.
"""

from __future__ import annotations

import csv
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class StudyInputError(Exception):
    """A missing or malformed input file; the message is one line."""


EXIT_BAD_INPUT = 2


def run_cli(prog: str, run, args) -> int:
    """The study tools' main(): run(args) returns the written paths, printed one a line; a
    StudyInputError becomes one line on stderr and exit code EXIT_BAD_INPUT."""
    try:
        written = run(args)
    except StudyInputError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for p in written:
        print(p)
    return 0


ITERATION_FIELDS = (
    "iteration",
    "max_abs_z1",
    "max_abs_z1dot",
    "max_abs_x1",
    "max_abs_x2",
    "constraint_violations",
    "barrier_breaches",
    "max_abs_u",
    "saturated_fraction",
    "tv_u",
)
# Needed for the convergence figure; the others are read when present.
REQUIRED_ITERATION_FIELDS = ("iteration", "max_abs_z1", "max_abs_z1dot")

CSV_REQUIRED = ("t", "x1", "x2", "x_r1", "x_r2")
CSV_CONTROL = ("u", "u_ilc", "u_robust")
CSV_NAME = re.compile(r"^(?P<stem>.+)[-_]trial(?P<trial>\d+)\.csv$")
KNOWN_CONTROLLERS = ("rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc")


def controller_from_stem(stem: str, known: tuple[str, ...] | list[str] = ()) -> str:
    """'paper-sim-pd-ilc' -> 'pd-ilc': the longest known controller name the stem ends with,
    else the part after the last '-' (or the whole stem)."""
    for name in sorted(set(KNOWN_CONTROLLERS) | set(known), key=len, reverse=True):
        if stem == name or stem.endswith("-" + name) or stem.endswith("_" + name):
            return name
    return stem.rsplit("-", 1)[-1]

# Names under which the scenario may carry the constraints ks1, ks2, kb1, kb2.
_ALIASES = {
    "ks1": ("ks1", "k_s1", "k_s_1", "ks_1"),
    "ks2": ("ks2", "k_s2", "k_s_2", "ks_2"),
    "kb1": ("kb1", "k_b1", "k_b_1", "kb_1"),
    "kb2": ("kb2", "k_b2", "k_b_2", "kb_2"),
}
# Pair forms: "ks": [ks1, ks2], "kb": [kb1, kb2].
_PAIRS = {"ks": ("ks1", "ks2"), "k_s": ("ks1", "ks2"), "kb": ("kb1", "kb2"), "k_b": ("kb1", "kb2")}


@dataclass
class Study:
    path: Path
    controller: str
    scenario: dict
    iterations: dict[str, np.ndarray]  # field -> values ordered by iteration
    constraints: dict[str, float] = field(default_factory=dict)


@dataclass
class Trial:
    path: Path
    controller: str
    trial: int
    columns: dict[str, np.ndarray]

    def has(self, *names: str) -> bool:
        return all(n in self.columns for n in names)


def find_constraints(scenario: object) -> dict[str, float]:
    """Search the scenario (any nesting) for ks1, ks2, kb1, kb2 [m, m/s]."""
    found: dict[str, float] = {}

    def number(v: object) -> float | None:
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0:
            return float(v)
        return None

    def walk(node: object) -> None:
        if isinstance(node, dict):
            for key, value in node.items():
                k = str(key).lower()
                for canon, names in _ALIASES.items():
                    if k in names and canon not in found and number(value) is not None:
                        found[canon] = number(value)  # type: ignore[assignment]
                if k in _PAIRS and isinstance(value, (list, tuple)) and len(value) == 2:
                    for canon, v in zip(_PAIRS[k], value):
                        if canon not in found and number(v) is not None:
                            found[canon] = number(v)  # type: ignore[assignment]
                walk(value)
        elif isinstance(node, list):
            for item in node:
                walk(item)

    walk(scenario)
    return found


def load_study(path: str | Path) -> Study:
    p = Path(path)
    if not p.is_file():
        raise StudyInputError(f"{p}: no such file")
    try:
        doc = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError) as e:
        raise StudyInputError(f"{p}: cannot read: {e}") from None
    except json.JSONDecodeError as e:
        raise StudyInputError(f"{p}: not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    if not isinstance(doc, dict):
        raise StudyInputError(f"{p}: top level must be a JSON object")
    controller = doc.get("controller")
    if not isinstance(controller, str) or not controller:
        raise StudyInputError(f"{p}: missing or empty string field 'controller'")
    scenario = doc.get("scenario", {})
    if not isinstance(scenario, dict):
        raise StudyInputError(f"{p}: field 'scenario' must be an object")
    its = doc.get("iterations")
    if not isinstance(its, list) or not its:
        raise StudyInputError(f"{p}: field 'iterations' must be a non-empty list")
    rows = []
    for n, row in enumerate(its):
        if not isinstance(row, dict):
            raise StudyInputError(f"{p}: iterations[{n}] must be an object")
        for f in REQUIRED_ITERATION_FIELDS:
            v = row.get(f, "missing")
            # null is how the runner writes a non-finite value: kept as NaN (a gap), with a warning.
            if v is not None and (not isinstance(v, (int, float)) or isinstance(v, bool)):
                raise StudyInputError(f"{p}: iterations[{n}].{f} missing or not a number")
        if row["iteration"] is None:
            raise StudyInputError(f"{p}: iterations[{n}].iteration missing or not a number")
        rows.append(row)
    rows.sort(key=lambda r: r["iteration"])
    iters = [r["iteration"] for r in rows]
    if len(set(iters)) != len(iters):
        raise StudyInputError(f"{p}: duplicate iteration numbers")
    data: dict[str, np.ndarray] = {}
    for f in ITERATION_FIELDS:
        vals = [r.get(f, "missing") for r in rows]
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals):
            data[f] = np.asarray([np.nan if v is None else v for v in vals], dtype=float)
    return Study(p, controller, scenario, data, find_constraints(scenario))


def load_trial(path: str | Path, known_controllers: tuple[str, ...] | list[str] = ()) -> Trial:
    p = Path(path)
    m = CSV_NAME.match(p.name)
    if not m:
        raise StudyInputError(f"{p}: file name must be <controller>_trial<N>.csv or <scenario>-<controller>-trial<N>.csv")
    if not p.is_file():
        raise StudyInputError(f"{p}: no such file")
    try:
        with p.open(newline="") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise StudyInputError(f"{p}: empty file (no header row)")
            header = [h.strip() for h in header]
            missing = [c for c in CSV_REQUIRED if c not in header]
            if missing:
                raise StudyInputError(f"{p}: missing column(s) {', '.join(missing)}")
            values: list[list[float]] = []
            for line_no, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != len(header):
                    raise StudyInputError(f"{p}: line {line_no} has {len(row)} fields, header has {len(header)}")
                try:
                    values.append([float(v) for v in row])
                except ValueError:
                    raise StudyInputError(f"{p}: line {line_no} has a non-numeric value") from None
    except OSError as e:
        raise StudyInputError(f"{p}: cannot read: {e}") from None
    except UnicodeDecodeError:
        raise StudyInputError(f"{p}: not a text CSV file") from None
    if len(values) < 2:
        raise StudyInputError(f"{p}: needs at least 2 data rows, has {len(values)}")
    arr = np.asarray(values, dtype=float)
    cols = {name: arr[:, i] for i, name in enumerate(header)}
    return Trial(p, controller_from_stem(m.group("stem"), known_controllers), int(m.group("trial")), cols)


def load_trials(csv_dir: str | Path, known_controllers: tuple[str, ...] | list[str] = ()) -> list[Trial]:
    d = Path(csv_dir)
    if not d.is_dir():
        raise StudyInputError(f"{d}: no such directory")
    files = sorted(f for f in d.iterdir() if CSV_NAME.match(f.name))
    if not files:
        raise StudyInputError(f"{d}: no <controller>_trial<N>.csv files")
    return [load_trial(f, known_controllers) for f in files]
