"""pmilc-plot: figures from synthetic study outputs, and one-line errors for bad input."""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from conftest import write_study_json, write_trial_csv

from pmilc_tools import plot_study
from pmilc_tools.study_io import find_constraints

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def red_pixels(path: Path) -> int:
    """Pixels of pure-ish red: the constraint / bound lines are the only red on the figures."""
    img = mpimg.imread(path)[..., :3]
    return int(np.count_nonzero((img[..., 0] > 0.9) & (img[..., 1] < 0.2) & (img[..., 2] < 0.2)))


def run_main(args: list[str], capsys) -> tuple[int, str, str]:
    rc = plot_study.main(args)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_all_figures_written_as_valid_pngs(study_dir: Path, capsys):
    out = study_dir / "figs"
    rc, stdout, _ = run_main(["--json", str(study_dir / "rcilc.json"), str(study_dir / "pd-ilc.json"),
                              "--csv-dir", str(study_dir / "csv"), "--out", str(out)], capsys)
    assert rc == 0
    expected = {"first_trial_x1.png", "first_trial_x2.png", "max_error_convergence.png",
                "control_rcilc.png", "control_pd-ilc.png"}
    assert {p.name for p in out.iterdir()} == expected
    assert len(stdout.splitlines()) == len(expected)  # each written path printed once
    for name in expected:
        path = out / name
        # A rendered 8-inch-wide figure with axes, lines and text compresses to well over 10 kB;
        # an empty canvas would be ~3 kB.
        assert path.stat().st_size > 10_000, name
        w, _ = png_size(path)
        assert w == 8 * plot_study.DPI  # figsize width 8 in at DPI
        img = mpimg.imread(path)
        assert img.std() > 0.05, f"{name} looks blank"
    # Fig. 8 has one panel per recorded trial: rcilc has trials 1 and 8, pd-ilc only 1.
    assert png_size(out / "control_rcilc.png")[1] == round(2 * 3.2 * plot_study.DPI)
    assert png_size(out / "control_pd-ilc.png")[1] == round(1 * 3.2 * plot_study.DPI)


def test_constraint_lines_follow_scenario(tmp_path: Path, capsys):
    """With ks1 in the scenario the x1 figure carries red constraint lines; without it, none."""
    csv_dir = tmp_path / "csv"
    csv_dir.mkdir()
    write_trial_csv(csv_dir / "rcilc_trial1.csv")
    with_c = write_study_json(tmp_path / "with.json", "rcilc")
    doc = json.loads(with_c.read_text())
    doc["scenario"] = {"name": "no constraints"}
    without = tmp_path / "without.json"
    without.write_text(json.dumps(doc))
    for src, out in ((with_c, "a"), (without, "b")):
        rc, _, _ = run_main(["--json", str(src), "--csv-dir", str(csv_dir), "--out", str(tmp_path / out)], capsys)
        assert rc == 0
    assert red_pixels(tmp_path / "a" / "first_trial_x1.png") > 500  # two full-width dashed lines
    assert red_pixels(tmp_path / "b" / "first_trial_x1.png") == 0
    # The CLI value overrides: --ks1 alone draws lines even without a scenario value.
    rc, _, _ = run_main(["--json", str(without), "--csv-dir", str(csv_dir), "--out", str(tmp_path / "c"),
                         "--ks1", "0.05"], capsys)
    assert rc == 0 and red_pixels(tmp_path / "c" / "first_trial_x1.png") > 500


def test_json_only_writes_convergence(study_dir: Path, capsys):
    out = study_dir / "only"
    rc, _, _ = run_main(["--json", str(study_dir / "rcilc.json"), "--out", str(out)], capsys)
    assert rc == 0
    assert [p.name for p in out.iterdir()] == ["max_error_convergence.png"]


def test_find_constraints_nested_and_pair_forms():
    assert find_constraints({"constraints": {"ks1": 0.05, "k_s2": 0.18}}) == {"ks1": 0.05, "ks2": 0.18}
    assert find_constraints({"a": [{"ks": [0.05, 0.1], "kb": [0.01, 0.035]}]}) == {
        "ks1": 0.05, "ks2": 0.1, "kb1": 0.01, "kb2": 0.035}
    assert find_constraints({"ks1": -1, "kb1": True, "kb2": "x"}) == {}  # not positive numbers: ignored


def _bad_cases(d: Path) -> list[tuple[list[str], str]]:
    good = write_study_json(d / "good.json", "rcilc")
    (d / "broken.json").write_text("{not json")
    (d / "list.json").write_text("[1, 2]")
    (d / "noctrl.json").write_text(json.dumps({"iterations": [{"iteration": 1, "max_abs_z1": 1, "max_abs_z1dot": 1}]}))
    (d / "noits.json").write_text(json.dumps({"controller": "x", "iterations": []}))
    (d / "nofield.json").write_text(json.dumps({"controller": "x", "iterations": [{"iteration": 1, "max_abs_z1": 1}]}))
    (d / "strfield.json").write_text(json.dumps(
        {"controller": "x", "iterations": [{"iteration": 1, "max_abs_z1": "big", "max_abs_z1dot": 1}]}))
    (d / "dupit.json").write_text(json.dumps({"controller": "x", "iterations": [
        {"iteration": 1, "max_abs_z1": 1, "max_abs_z1dot": 1}, {"iteration": 1, "max_abs_z1": 1, "max_abs_z1dot": 1}]}))

    def csvdir(name: str, content: str | None) -> str:
        sub = d / name
        sub.mkdir()
        if content is not None:
            (sub / "rcilc_trial1.csv").write_text(content)
        return str(sub)

    good_csv = write_trial_csv(d / "g.csv").read_text()
    header, first, *rest = good_csv.splitlines()
    cases = [
        (["--json", str(d / "missing.json")], "no such file"),
        (["--json", str(d / "broken.json")], "not valid JSON"),
        (["--json", str(d / "list.json")], "must be a JSON object"),
        (["--json", str(d / "noctrl.json")], "'controller'"),
        (["--json", str(d / "noits.json")], "'iterations'"),
        (["--json", str(d / "nofield.json")], "max_abs_z1dot missing"),
        (["--json", str(d / "strfield.json")], "max_abs_z1 missing or not a number"),
        (["--json", str(d / "dupit.json")], "duplicate iteration"),
        (["--json", str(good), str(good)], "more than one --json"),
        (["--json", str(good), "--csv-dir", str(d / "nodir")], "no such directory"),
        (["--json", str(good), "--csv-dir", csvdir("empty", None)], "no <controller>_trial<N>.csv"),
        (["--json", str(good), "--csv-dir", csvdir("hdr", "")], "empty file"),
        (["--json", str(good), "--csv-dir", csvdir("cols", "t,k,x1\n0,0,0\n1,1,1\n")], "missing column(s) x2"),
        (["--json", str(good), "--csv-dir", csvdir("nan", "\n".join([header, first, "a" + rest[0]] + rest[1:]))],
         "line 3 has a non-numeric value"),
        (["--json", str(good), "--csv-dir", csvdir("short", "\n".join([header, first, "1,2"] + rest))],
         "line 3 has 2 fields"),
        (["--json", str(good), "--csv-dir", csvdir("onerow", "\n".join([header, first]))], "at least 2 data rows"),
    ]
    return cases


def test_bad_inputs_exit_2_with_one_line(tmp_path: Path, capsys):
    for args, expected in _bad_cases(tmp_path):
        rc, stdout, err = run_main(args + ["--out", str(tmp_path / "figs")], capsys)
        assert rc == 2, (args, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith("pmilc-plot: error: ") and expected in lines[0], (expected, lines[0])
        assert stdout == ""
    assert not (tmp_path / "figs").exists() or not any((tmp_path / "figs").iterdir())


def test_module_entry_exit_codes(tmp_path: Path):
    """The real process: exit 2 for a missing file and for a usage error (argparse)."""
    cmd = [sys.executable, "-m", "pmilc_tools.plot_study"]
    r = subprocess.run(cmd + ["--json", str(tmp_path / "nope.json"), "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.strip().endswith("no such file")
    r = subprocess.run(cmd + ["--json", "x.json"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--out" in r.stderr
    r = subprocess.run(cmd + ["--json", "x.json", "--out", "o", "--ks1", "-3"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "positive" in r.stderr


def test_runner_style_names_via_csv_files(tmp_path: Path, capsys):
    """pmilc-sim --plot passes --csv <scenario>-<controller>-trial<N>.csv files."""
    write_study_json(tmp_path / "study.json", "pd-ilc")
    files = [write_trial_csv(tmp_path / "paper-sim-pd-ilc-trial1.csv"),
             write_trial_csv(tmp_path / "paper-sim-pd-ilc-trial20.csv", err=0.001)]
    out = tmp_path / "figs"
    rc, _, _ = run_main(["--json", str(tmp_path / "study.json"), "--csv", *map(str, files), "--out", str(out)], capsys)
    assert rc == 0
    # Both files are recognised as controller "pd-ilc" (not "ilc"): one control figure with two panels.
    assert sorted(p.name for p in out.iterdir()) == ["control_pd-ilc.png", "first_trial_x1.png",
                                                     "first_trial_x2.png", "max_error_convergence.png"]
    assert png_size(out / "control_pd-ilc.png")[1] == round(2 * 3.2 * plot_study.DPI)


def test_controller_from_stem():
    from pmilc_tools.study_io import controller_from_stem
    assert controller_from_stem("paper-sim-inverse-ilc") == "inverse-ilc"
    assert controller_from_stem("rcilc") == "rcilc"
    assert controller_from_stem("fig9-mine", ["mine"]) == "mine"
    assert controller_from_stem("x-unknownctl") == "unknownctl"


def test_null_metrics_plot_with_warning(tmp_path: Path, capsys):
    """The runner writes non-finite metrics as null: plotted as a gap, one warning line, exit 0."""
    src = write_study_json(tmp_path / "s.json", "rcilc")
    doc = json.loads(src.read_text())
    doc["iterations"][3]["max_abs_z1"] = None
    src.write_text(json.dumps(doc))
    rc, _, err = run_main(["--json", str(src), "--out", str(tmp_path / "o")], capsys)
    assert rc == 0 and (tmp_path / "o" / "max_error_convergence.png").is_file()
    assert "warning" in err and "max_abs_z1" in err and len(err.strip().splitlines()) == 1


def _capture_figures(monkeypatch) -> list:
    """Keep every figure the module closes, to inspect its axes after main() returns."""
    figs: list = []
    monkeypatch.setattr(plot_study.plt, "close", lambda fig: figs.append(fig))
    return figs


def _diverging_csv(path: Path) -> Path:
    """A trial whose commanded u explodes to 1e16 Pa (as rcilc-paper at 1 kHz) while the valve clamps
    the applied pressure to [0, 6e5] Pa: P_applied = clip(P0 + u)."""
    write_trial_csv(path)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    iu, icmd, iapp = header.index("u"), header.index("P_cmd"), header.index("P_applied")
    out = [lines[0]]
    for k, line in enumerate(lines[1:]):
        f = line.split(",")
        if 600 <= k < 610:  # ten ticks of divergence, alternating sign
            u = 1e16 * (-1) ** k
            f[iu], f[icmd], f[iapp] = f"{u:.9g}", f"{1.8e5 + u:.9g}", f"{min(max(1.8e5 + u, 0.0), 6e5):.9g}"
        out.append(",".join(f))
    path.write_text("\n".join(out) + "\n")
    return path


def test_u_symlog_and_applied_line(tmp_path: Path, capsys, monkeypatch):
    src = write_study_json(tmp_path / "s.json", "rcilc-paper")
    csv = _diverging_csv(tmp_path / "paper-sim-rcilc-paper-trial1.csv")
    figs = _capture_figures(monkeypatch)
    rc, _, _ = run_main(["--json", str(src), "--csv", str(csv), "--out", str(tmp_path / "lin")], capsys)
    assert rc == 0
    lin = [f for f in figs if "control signal" in f.axes[0].get_title()][0].axes[0]
    assert lin.get_yscale() == "linear" and len(lin.get_lines()) == 3  # default unchanged: u, u_ilc, u_r
    figs.clear()
    rc, _, _ = run_main(["--json", str(src), "--csv", str(csv), "--out", str(tmp_path / "sym"), "--u-scale", "symlog",
                         "--u-linthresh", "500", "--show-applied", "--title", "paper-sim"], capsys)
    assert rc == 0
    ax = [f for f in figs if "control signal" in f.axes[0].get_title()][0].axes[0]
    assert ax.get_yscale() == "symlog" and ax.get_title().startswith("paper-sim: ")
    assert ax.get_ylim()[1] >= 1e13  # the 1e16 Pa = 1e13 kPa spike stays inside the axes
    applied = [ln for ln in ax.get_lines() if "applied" in ln.get_label()][0].get_ydata()
    # Independent value: the valve clamp of the diverging ticks gives 6e5 - 1.8e5 = 420 kPa up and
    # 0 - 1.8e5 = -180 kPa down; elsewhere P_applied = P_cmd, so applied = u (|u| <= 120 kPa here).
    # Tolerance 1e-6 kPa: the CSV carries 9 significant digits of values ~1e5 Pa.
    assert abs(applied.max() - 420.0) < 1e-6 and abs(applied.min() + 180.0) < 1e-6


def test_error_scale_log(study_dir: Path, capsys, monkeypatch):
    figs = _capture_figures(monkeypatch)
    rc, _, _ = run_main(["--json", str(study_dir / "rcilc.json"), "--out", str(study_dir / "a")], capsys)
    assert rc == 0 and all(a.get_yscale() == "linear" and a.get_ylim()[0] == 0.0 for a in figs[0].axes)
    figs.clear()
    rc, _, _ = run_main(["--json", str(study_dir / "rcilc.json"), "--out", str(study_dir / "b"),
                         "--error-scale", "log"], capsys)
    assert rc == 0 and [a.get_yscale() for a in figs[0].axes] == ["log", "log"]
    # Errors 0.01·e^{-0.3(i-1)}, i = 1..20: the log axes must span min..max (3.3e-5 … 0.01 m).
    lo, hi = figs[0].axes[0].get_ylim()
    assert lo <= 0.01 * math.exp(-0.3 * 19) and hi >= 0.01
