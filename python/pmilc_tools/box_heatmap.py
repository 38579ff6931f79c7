"""Issue 14's robustness box as a table and a heat map, from pmilc-sweep CSVs (one per law setting).

    python -m pmilc_tools.box_heatmap --run shipped=box-shipped.csv --run option=box-option.csv \
        --figure docs/results/robust/box-heatmap.png --doc docs/results-robust.md --command "scripts/robust-box.sh ..."

Rows of the heat map: the nominal plant, the 9 single-factor edges and the 32 corners (random interior
points go to the table only); columns: load × setting. A cell is the worst max|z1| of trials 20–100 over
the noise seeds (log colour scale, mm); a cell with constraint violations is marked "V", one with
true-state barrier breaches from trial 2 (and no violation) "b". The table counts, per load, kind of
point and setting, the plants with violations / breaches, the worst max|z1| at trial 10 and over trials
20–100, and the plants that miss one of the issue's goals (pmilc-sweep's own verdict, column "goals").

With --section TITLE the table and the figure replace (or are appended as) that section of --doc, the
rest of the page kept; a whole-page write (no --section) keeps the page's existing sections after it,
so scripts/robust-box.sh and scripts/baselines-box.sh each regenerate their own part.
"""
from __future__ import annotations

import argparse
import csv
import math
import re
from collections import OrderedDict
from pathlib import Path

KINDS = ("nominal", "edge", "corner", "random")


def read_rows(path: str) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"scenario", "kind", "label", "seed", "violations", "breaches_from_2", "z1_t10_m", "worst_20_m", "goals"}
    if not rows or not need <= set(rows[0]):
        raise SystemExit(f"box_heatmap: {path} is not a pmilc-sweep CSV (columns {sorted(need)} needed)")
    return rows


def _num(v: str) -> float:
    return float(v) if v not in ("", "nan") else math.nan


def _max(values) -> float:
    """The largest value, NaN (a trial the run does not have) ignored; NaN if there is none."""
    vals = [v for v in values if not math.isnan(v)]
    return max(vals) if vals else math.nan


def summary_table(runs: "OrderedDict[str, list[dict]]") -> list[str]:
    names = list(runs)
    head = "| load | points | " + " | ".join(
        f"{n}: violations / breaches ≥2 / worst t10 / worst 20–100 / goal misses" for n in names) + " |"
    lines = [head, "|---|---|" + "---|" * len(names)]
    scenarios = list(OrderedDict.fromkeys(r["scenario"] for rows in runs.values() for r in rows))
    for sc in scenarios:
        for kind in KINDS:
            cells, count = [], 0
            for n in names:
                rs = [r for r in runs[n] if r["scenario"] == sc and r["kind"] == kind]
                if not rs:
                    cells.append("—")
                    continue
                count = len(rs)
                t10 = _max(_num(r["z1_t10_m"]) for r in rs) * 1e3
                w = _max(_num(r["worst_20_m"]) for r in rs) * 1e3
                cells.append(f"{sum(int(r['violations']) > 0 for r in rs)} / {sum(int(r['breaches_from_2']) > 0 for r in rs)}"
                             f" / {t10:.3f} / {w:.3f} mm / {sum(r['goals'] != 'ok' for r in rs)}")
            if count:
                lines.append(f"| {sc} | {kind} ×{count} | " + " | ".join(cells) + " |")
    return lines


def heatmap(runs: "OrderedDict[str, list[dict]]", out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.colors import LogNorm

    first = next(iter(runs.values()))
    labels = list(OrderedDict.fromkeys(r["label"] for r in first if r["kind"] != "random"))
    scenarios = list(OrderedDict.fromkeys(r["scenario"] for r in first))
    cols = [(sc, n) for sc in scenarios for n in runs]
    val = np.full((len(labels), len(cols)), np.nan)
    mark = [["" for _ in cols] for _ in labels]
    for j, (sc, n) in enumerate(cols):
        for i, lab in enumerate(labels):
            rs = [r for r in runs[n] if r["scenario"] == sc and r["label"] == lab]
            if not rs:
                continue
            val[i, j] = _max(_num(r["worst_20_m"]) for r in rs) * 1e3
            if any(int(r["violations"]) > 0 for r in rs):
                mark[i][j] = "V"
            elif any(int(r["breaches_from_2"]) > 0 for r in rs):
                mark[i][j] = "b"
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(cols), 0.8 + 0.22 * len(labels)))
    im = ax.imshow(np.clip(val, 0.01, None), aspect="auto", cmap="viridis", norm=LogNorm(vmin=0.01, vmax=5.0))
    for i in range(len(labels)):
        for j in range(len(cols)):
            if mark[i][j]:
                ax.text(j, i, mark[i][j], ha="center", va="center", color="white" if val[i, j] < 0.3 else "black",
                        fontsize=7)
    ax.set_yticks(range(len(labels)), labels, fontsize=6)
    ax.set_xticks(range(len(cols)), [f"{sc.replace('rig-realistic', 'rig')}\n{n}" for sc, n in cols], fontsize=7)
    ax.set_title("worst max|z1| trials 20–100 [mm] (V: violations, b: breaches ≥ trial 2)", fontsize=8)
    fig.colorbar(im, ax=ax, label="mm")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


_SECTION = re.compile(r"<!-- section (?P<title>[^:]+): generated.*?<!-- end of section (?P=title) -->\n?", re.S)


def section_block(title: str, body: list[str]) -> str:
    return "\n".join([f"<!-- section {title}: generated by python/pmilc_tools/box_heatmap.py --section; edits are "
                      "overwritten -->", f"## {title}", "", *body, f"<!-- end of section {title} -->", ""])


def put_section(text: str, title: str, block: str) -> str:
    """text with its section `title` replaced by block (appended when absent)."""
    for m in _SECTION.finditer(text):
        if m.group("title") == title:
            return text[:m.start()] + block + text[m.end():]
    return text.rstrip("\n") + "\n\n" + block


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="box_heatmap", description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True, help="NAME=pmilc-sweep.csv (one per law setting)")
    ap.add_argument("--figure", required=True, help="the heat map (PNG)")
    ap.add_argument("--doc", help="write a markdown page with the table and the figure")
    ap.add_argument("--command", default="", help="the command that produced the CSVs (written in the page)")
    ap.add_argument("--section", help="write only this section of --doc (the rest of the page kept)")
    ap.add_argument("--intro", default="", help="a paragraph written before the section's command")
    a = ap.parse_args(argv)
    runs: OrderedDict[str, list[dict]] = OrderedDict()
    for spec in a.run:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise SystemExit(f"box_heatmap: --run {spec!r}: NAME=FILE")
        runs[name] = read_rows(path)
    fig = heatmap(runs, Path(a.figure))
    table = summary_table(runs)
    if a.doc:
        doc = Path(a.doc)
        rel = Path(fig).resolve().relative_to(doc.resolve().parent) if Path(fig).resolve().is_relative_to(
            doc.resolve().parent) else Path(fig)
        old = doc.read_text() if doc.exists() else ""
        body = ["```", a.command or "(command not given)", "```", "", *table, "", f"![robustness box heat map]({rel})", ""]
        if a.section:
            intro = [a.intro, ""] if a.intro else []
            doc.write_text(put_section(old, a.section, section_block(a.section, [*intro, "Produced by:", "", *body])))
        else:
            text = ["# Issue 14: the robustness box", "",
                    "<!-- generated by python/pmilc_tools/box_heatmap.py (scripts/robust-box.sh); edits are overwritten -->", "",
                    "pmilc-sweep at 1 kHz on the true plant state; the box and the columns as in docs/control.md,",
                    "\"Robustness box\". Produced by:", "", *body]
            kept = [m.group(0) for m in _SECTION.finditer(old)]
            doc.write_text("\n".join(text) + ("\n" + "\n".join(kept) if kept else ""))
    print("\n".join(table))
    print(f"box_heatmap: wrote {fig}" + (f" and {a.doc}" if a.doc else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
