"""Per-trial tables of every run in docs/results/data/ as Markdown, written into docs/results.md
between the GENERATED markers (called by scripts/study-all.sh; rerunnable alone:
    .venv/bin/python docs/results/make_tables.py)
Columns are the JSON fields of pmilc-sim (issue 3); units in the header."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
DOC = HERE.parent / "results.md"
BEGIN, END = "<!-- BEGIN GENERATED TABLES (docs/results/make_tables.py) -->", "<!-- END GENERATED TABLES -->"
ORDER = ["paper-sim", "paper-sim-qc", "paper-exp", "paper-exp-qc", "fig9-10kg", "fig9-10kg-qc", "fig9-noload",
         "fig9-noload-qc", "paper-sim-reduced", "paper-sim-reduced-qc", "rig-realistic"]
CONTROLLERS = ["rcilc", "rcilc-paper", "pd-ilc", "inverse-ilc", "noilc"]


def fmt(v, spec: str = ".3g") -> str:
    return "null" if v is None else format(v, spec)


def table(doc: dict) -> list[str]:
    out = ["| trial | max\\|z1\\| [m] | max\\|ż1\\| [m/s] | max\\|z2\\| [m/s] | max\\|x1\\| [m] | max\\|x2\\| [m/s] | viol [ticks] "
           "| breach [ticks] | max\\|u\\| cmd [Pa] | max\\|u\\| applied [Pa] | sat share | TV(u) [Pa] | E(T) | ΔE |",
           "|" + "---|" * 14]
    for r in doc["iterations"]:
        out.append("| " + " | ".join([str(r["iteration"]), fmt(r["max_abs_z1"]), fmt(r["max_abs_z1dot"]),
                                       fmt(r.get("max_abs_z2")), fmt(r["max_abs_x1"]), fmt(r["max_abs_x2"]),
                                       str(r["constraint_violations"]), str(r["barrier_breaches"]),
                                       fmt(r["max_abs_u"]), fmt(r.get("max_abs_u_applied")),
                                       fmt(r["saturated_fraction"], ".3f"), fmt(r["tv_u"]), fmt(r.get("E_T")),
                                       fmt(r.get("dE"))]) + " |")
    return out


def main() -> int:
    lines = [BEGIN, ""]
    names = [n for n in ORDER if (DATA / n).is_dir()] + sorted(
        p.name for p in DATA.iterdir() if p.is_dir() and p.name not in ORDER and p.name != "sweep")
    for name in names:
        d = DATA / name
        lines += [f"### {name}", "", "```", (d / "feasibility.txt").read_text().rstrip(), "```", ""]
        for c in CONTROLLERS:
            js, txt = d / f"{c}.json", d / f"{c}.txt"
            if js.is_file():
                doc = json.loads(js.read_text())
                sc = doc["scenario"]
                lines += [f"**{name} / {c}** (dt = {sc['dt_s']:g} s, N = {sc['ticks_per_trial']}; "
                          f"[JSON](results/data/{name}/{c}.json), [log](results/data/{name}/{c}.txt))", ""]
                lines += table(doc) + [""]
            elif txt.is_file():
                skip = [ln for ln in txt.read_text().splitlines() if ln.startswith("SKIPPED")]
                lines += [f"**{name} / {c}**: {skip[0] if skip else 'no result'}", ""]
    lines.append(END)
    text = DOC.read_text() if DOC.is_file() else f"{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        print(f"make_tables: {DOC} lacks the GENERATED markers", file=sys.stderr)
        return 2
    new = re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: "\n".join(lines), text, flags=re.S)
    DOC.write_text(new)
    print(f"make_tables: {len(names)} scenarios written into {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
