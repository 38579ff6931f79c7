"""box_heatmap (issue 14's robustness box as a table and a heat map): counts on a synthetic pmilc-sweep CSV
whose answers are known by construction, the page it writes, and a clear exit on a file that is not one."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from pmilc_tools import box_heatmap

COLUMNS = ["scenario", "kind", "label", "force", "spring", "damping", "lag_s", "noise_m", "seed", "violations",
           "breaches_from_2", "z1_t1_m", "z1_t5_m", "z1_t10_m", "z1_t20_m", "worst_20_m", "z1_last_m", "tv_ratio",
           "wall_s", "goals", "error"]


def sweep_csv(path: Path, rows: list[tuple]) -> Path:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for sc, kind, label, seed, viol, br, t10, worst, goals in rows:
            w.writerow({**{c: "1" for c in COLUMNS}, "scenario": sc, "kind": kind, "label": label, "seed": seed,
                        "violations": viol, "breaches_from_2": br, "z1_t10_m": t10, "worst_20_m": worst,
                        "goals": goals, "error": ""})
    return path


def test_table_counts_and_page(tmp_path: Path) -> None:
    a = sweep_csv(tmp_path / "a.csv", [
        ("rig", "nominal", "nominal", 1, 0, 0, 3e-5, 2e-5, "ok"),
        ("rig", "edge", "K+", 1, 0, 5, 4e-4, 3e-4, "5 breaches from trial 2"),
        ("rig", "edge", "K+", 2, 2, 0, 6e-4, 1e-4, "2 violations"),
        ("rig", "edge", "B-", 1, 0, 0, 1e-4, 9e-5, "ok"),
    ])
    b = sweep_csv(tmp_path / "b.csv", [
        ("rig", "nominal", "nominal", 1, 0, 0, 2e-5, 1e-5, "ok"),
        ("rig", "edge", "K+", 1, 0, 0, 1e-4, 1e-4, "ok"),
        ("rig", "edge", "K+", 2, 0, 0, 1e-4, 1.2e-4, "ok"),
        ("rig", "edge", "B-", 1, 0, 0, 1e-4, 9e-5, "ok"),
    ])
    fig, doc = tmp_path / "fig" / "box.png", tmp_path / "box.md"
    assert box_heatmap.main(["--run", f"shipped={a}", "--run", f"option={b}", "--figure", str(fig), "--doc", str(doc),
                             "--command", "made by hand"]) == 0
    assert fig.stat().st_size > 1000
    text = doc.read_text()
    assert "made by hand" in text and "![robustness box heat map](fig/box.png)" in text
    # edges: shipped 1 plant-run with violations, 1 with breaches, worst t10 0.6 mm, worst 20–100 0.3 mm, 2 misses
    assert "| rig | edge ×3 | 1 / 1 / 0.600 / 0.300 mm / 2 | 0 / 0 / 0.100 / 0.120 mm / 0 |" in text
    assert "| rig | nominal ×1 | 0 / 0 / 0.030 / 0.020 mm / 0 | 0 / 0 / 0.020 / 0.010 mm / 0 |" in text


def test_not_a_sweep_csv_exits_with_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(SystemExit, match="not a pmilc-sweep CSV"):
        box_heatmap.main(["--run", f"x={bad}", "--figure", str(tmp_path / "f.png")])
    with pytest.raises(SystemExit, match="NAME=FILE"):
        box_heatmap.main(["--run", "nofile", "--figure", str(tmp_path / "f.png")])


def test_a_section_keeps_the_page_and_the_page_keeps_its_sections(tmp_path: Path) -> None:
    # scripts/baselines-box.sh writes one section of the page scripts/robust-box.sh writes whole: each run
    # replaces only its own part.
    a = sweep_csv(tmp_path / "a.csv", [("rig", "nominal", "nominal", 1, 0, 0, 3e-5, 2e-5, "ok")])
    b = sweep_csv(tmp_path / "b.csv", [("rig", "nominal", "nominal", 1, 0, 0, 5e-5, 4e-5, "ok")])
    fig, doc = tmp_path / "box.png", tmp_path / "box.md"
    page = ["--figure", str(fig), "--doc", str(doc)]
    assert box_heatmap.main(["--run", f"shipped={a}", *page, "--command", "whole page"]) == 0
    sec = ["--figure", str(tmp_path / "laws.png"), "--doc", str(doc), "--section", "Every law"]
    assert box_heatmap.main(["--run", f"noilc={b}", *sec, "--command", "first", "--intro", "the laws"]) == 0
    assert box_heatmap.main(["--run", f"noilc={b}", *sec, "--command", "second"]) == 0  # replaced, not appended
    text = doc.read_text()
    assert "whole page" in text and text.count("## Every law") == 1 and "second" in text and "first" not in text
    assert "| rig | nominal ×1 | 0 / 0 / 0.050 / 0.040 mm / 0 |" in text
    assert box_heatmap.main(["--run", f"shipped={a}", *page, "--command", "page again"]) == 0
    text = doc.read_text()
    assert "page again" in text and "whole page" not in text and text.count("## Every law") == 1 and "second" in text
    assert text.index("page again") < text.index("## Every law")
