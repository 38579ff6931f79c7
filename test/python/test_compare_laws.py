"""pmilc-compare (issue 9 side-by-side tables): verdicts on a synthetic JSON set whose answers are
known by construction, the exact u_r against pmilc-sim's feasibility report, and one real run.

The real-run tests need pmilc-sim: PMILC_SIM (set by ctest) or skipped when unset."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from pmilc_tools import compare_laws

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "configs" / "rig-realistic.toml"
TV_EXACT_RIG = 6.90e5  # [Pa] docs/control.md's TV(exact u_r), 49 N


def run_json(path: Path, scenario: str, law: str, seed: int, z1_mm: list[float], violations=None,
             breaches=None, tv_u: float = 1e6) -> Path:
    n = len(z1_mm)
    violations = violations or [0] * n
    breaches = breaches or [0] * n
    its = [{"iteration": i + 1, "max_abs_z1": z1_mm[i] * 1e-3, "max_abs_z1dot": 0.01, "constraint_violations":
            violations[i], "barrier_breaches": breaches[i], "tv_u": tv_u} for i in range(n)]
    doc = {"scenario": {"name": scenario, "seed": seed, "ks1": 0.05, "ks2": 0.1, "kb1": 0.005, "kb2": 0.035,
                        "ticks_per_trial": 2000}, "controller": law, "iterations": its}
    path.write_text(json.dumps(doc))
    return path


def table_rows(doc: str, scenario: str) -> dict[tuple[str, int], list[str]]:
    """(law, seed) -> cells of the scenario's generated table."""
    section = doc.split(f"\n## {scenario}\n", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 12 and cells[1].isdigit():
            rows[(cells[0], int(cells[1]))] = cells
    return rows


def verdicts(cells: list[str]) -> dict[str, str]:
    return dict(v.rsplit(": ", 1) for v in cells[11].split(", "))


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """rig-realistic (goals known by construction) and rig-realistic-10kg, 100 trials each; built once."""
    tmp_path = tmp_path_factory.mktemp("synthetic")
    d = tmp_path / "json"
    d.mkdir()
    good = [0.5] + [0.1] * 99            # 0.1 mm from trial 2: passes 0.5 mm @5 and 0.15 mm @20–100
    files = [run_json(d / f"rcilc-{s}.json", "rig-realistic", "rcilc", s, good, tv_u=1.5 * TV_EXACT_RIG)
             for s in (1, 2, 3)]
    one_violation = [0] * 100
    one_violation[49] = 1                # a single violating tick in trial 50
    files.append(run_json(d / "pd.json", "rig-realistic", "pd-ilc", 1, good, violations=one_violation))
    breach_t1 = [7] + [0] * 99           # trial 1 does not count for "breaches ≥ 2"
    late_drift = good[:60] + [0.2] + good[61:]
    files.append(run_json(d / "paper.json", "rig-realistic", "rcilc-paper", 1, late_drift, breaches=breach_t1,
                          tv_u=3.0 * TV_EXACT_RIG))
    breach_t2 = [0, 1] + [0] * 98
    slow = [30.0] * 4 + [0.6] + [0.1] * 95
    files.append(run_json(d / "inv.json", "rig-realistic", "inverse-ilc", 1, slow, breaches=breach_t2))
    files.append(run_json(d / "kg-ok.json", "rig-realistic-10kg", "rcilc", 1, [1.0] * 9 + [0.29] * 91))
    late_transient = [1.0] * 9 + [0.1] * 60 + [0.31] + [0.1] * 30  # "by trial 10" = every trial 10..100
    files.append(run_json(d / "kg-bad.json", "rig-realistic-10kg", "pd-ilc", 1, late_transient))
    out = tmp_path / "out"
    rc = compare_laws.main(["--json", *map(str, files), "--config", str(RIG), "--out", str(out),
                            "--doc", str(tmp_path / "page.md"), "--command", "the command"])
    assert rc == 0
    return (tmp_path / "page.md").read_text(), out


def test_verdicts_follow_the_goals(synthetic):
    doc, _ = synthetic
    rows = table_rows(doc, "rig-realistic")
    assert {law for law, _ in rows} == {"rcilc", "pd-ilc", "rcilc-paper", "inverse-ilc"}
    for seed in (1, 2, 3):
        assert set(verdicts(rows[("rcilc", seed)]).values()) == {"PASS"}
    pd = rows[("pd-ilc", 1)]
    assert pd[2] == "1" and verdicts(pd)["violations"] == "FAIL"
    paper = verdicts(rows[("rcilc-paper", 1)])
    assert rows[("rcilc-paper", 1)][3] == "0"  # the trial-1 breaches are not counted
    assert paper["breaches ≥ 2"] == "PASS"
    assert paper["z1 t20–100 ≤ 0.15 mm"] == "FAIL"  # one trial at 0.2 mm in 20..100 is enough
    assert paper["TV ≤ 2.5×"] == "FAIL"
    inv = verdicts(rows[("inverse-ilc", 1)])
    assert inv["breaches ≥ 2"] == "FAIL" and inv["z1 t5–100 ≤ 0.5 mm"] == "FAIL"
    assert inv["z1 t20–100 ≤ 0.15 mm"] == "PASS" and inv["violations"] == "PASS"
    kg = table_rows(doc, "rig-realistic-10kg")
    assert verdicts(kg[("rcilc", 1)]) == {"violations": "PASS", "z1 t10–100 ≤ 0.3 mm": "PASS"}
    assert verdicts(kg[("pd-ilc", 1)])["z1 t10–100 ≤ 0.3 mm"] == "FAIL"
    assert "not run: noilc" in doc
    assert "| rcilc | 3/3 seeds |" in doc  # summary: all verdicts of all three seeds pass


def test_table_numbers(synthetic):
    doc, _ = synthetic
    cells = table_rows(doc, "rig-realistic")[("rcilc", 1)]
    # z1 t1/t5/t10/t20/t100 and max t20–100 [mm]; TV ratio = 1.5 TV_EXACT_RIG / computed TV (≈ 1.5)
    assert cells[4:10] == ["0.5", "0.1", "0.1", "0.1", "0.1", "0.1"]
    assert float(cells[10]) == pytest.approx(1.5, rel=0.01)  # the 6.90e5 Pa reference has 3 digits
    inv = table_rows(doc, "rig-realistic")[("inverse-ilc", 1)]
    assert inv[4] == "30" and inv[5] == "0.6"


def test_outputs(synthetic):
    doc, out = synthetic
    for sc in ("rig-realistic", "rig-realistic-10kg"):
        for name in ("error.png", "violations.png"):
            assert (out / "figures" / sc / name).stat().st_size > 10_000
            assert f"figures/{sc}/{name})" in doc
        kept = json.loads((out / "data" / f"{sc}.json").read_text())
        assert kept["scenario"] == sc and "rcilc" in kept["runs"]
    kept = json.loads((out / "data" / "rig-realistic.json").read_text())
    assert sorted(kept["runs"]["rcilc"]) == ["1", "2", "3"]
    assert kept["runs"]["pd-ilc"]["1"]["constraint_violations"][49] == 1
    assert "no tracking figure" in doc  # no --csv-dir: said, not silently missing
    assert "the command" in doc


def test_exact_u_r_total_variation():
    """TV over one trial of the nominal model's exact u_r: docs/control.md's 6.90e5 / 4.76e5 / 9.11e5 Pa
    (3 digits; the 10 kg and 0.1 kg values to ±0.3 %, their last digit differs by rounding)."""
    for name, tv in (("rig-realistic", 6.90e5), ("rig-realistic-10kg", 4.76e5), ("rig-realistic-noload", 9.11e5),
                     ("rig-realistic-model-error", 6.90e5)):  # the model's u_r: the plant's error not included
        m = compare_laws.read_scenario(ROOT / "configs" / f"{name}.toml")
        assert m.name == name
        assert compare_laws.total_variation(m.u_r) == pytest.approx(tv, rel=3e-3)
    assert m.u_range == (-1.8e5, 4.2e5)


@pytest.mark.parametrize("bad, message", [
    ({"controller": "rcilc", "iterations": [{"iteration": 1, "max_abs_z1": 0.1, "max_abs_z1dot": 0.1,
                                             "constraint_violations": 0, "barrier_breaches": 0}],
      "scenario": {"name": "rig-realistic"}}, "integer 'seed'"),
    ({"controller": "rcilc", "iterations": [{"iteration": 1, "max_abs_z1": 0.1, "max_abs_z1dot": 0.1}],
      "scenario": {"name": "rig-realistic", "seed": 1}}, "lack 'constraint_violations'"),
])
def test_bad_input_one_line(tmp_path, capsys, bad, message):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(bad))
    rc = compare_laws.main(["--json", str(f), "--out", str(tmp_path / "o"), "--doc", str(tmp_path / "d.md")])
    err = capsys.readouterr().err
    assert rc == compare_laws.EXIT_BAD_INPUT
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_duplicate_run_refused(tmp_path, capsys):
    a = run_json(tmp_path / "a.json", "rig-realistic", "rcilc", 1, [0.1])
    b = run_json(tmp_path / "b.json", "rig-realistic", "rcilc", 1, [0.2])
    rc = compare_laws.main(["--json", str(a), str(b), "--out", str(tmp_path / "o"), "--doc", str(tmp_path / "d.md")])
    assert rc == compare_laws.EXIT_BAD_INPUT and "seed 1 also in" in capsys.readouterr().err


# ---------------------------------------------------------------- with the real pmilc-sim
SIM = os.environ.get("PMILC_SIM")
needs_sim = pytest.mark.skipif(not SIM, reason="PMILC_SIM not set (ctest sets it)")


@needs_sim
def test_real_three_trial_run(tmp_path):
    assert Path(SIM).is_file(), f"PMILC_SIM={SIM} does not exist: build pmilc-sim"
    jsons, report = [], ""
    for law in ("rcilc", "pd-ilc"):
        j = tmp_path / f"{law}.json"
        r = subprocess.run([SIM, "--config", str(RIG), "--controller", law, "--iterations", "3", "--json", str(j),
                            "--csv", str(tmp_path / "csv"), "--csv-trials", "1,3", "--quiet"],
                           capture_output=True, text=True, timeout=60, check=True)
        jsons.append(j)
        report = r.stdout
    out = tmp_path / "out"
    assert compare_laws.main(["--json", *map(str, jsons), "--csv-dir", str(tmp_path / "csv"), "--config", str(RIG),
                              "--out", str(out), "--doc", str(tmp_path / "page.md")]) == 0
    doc = (tmp_path / "page.md").read_text()
    rows = table_rows(doc, "rig-realistic")
    sim = json.loads((tmp_path / "rcilc.json").read_text())["iterations"]
    rc = rows[("rcilc", 1)]
    assert rc[2] == str(sum(i["constraint_violations"] for i in sim))
    assert float(rc[4]) == pytest.approx(sim[0]["max_abs_z1"] * 1e3, rel=5e-3)  # 3 significant digits
    assert rc[6:10] == ["—"] * 4  # no trials 10, 20, 100 in a 3-trial run
    v = verdicts(rc)
    assert v["z1 t20–100 ≤ 0.15 mm"] == "n/a" and v["TV ≤ 2.5×"] == "n/a"
    # pd-ilc starts from u ≡ 0: x stays at 0, so max|z1| of trial 1 = max x_r1 = 30 mm
    assert float(rows[("pd-ilc", 1)][4]) == pytest.approx(30.0, abs=0.05)
    assert (out / "figures" / "rig-realistic" / "tracking.png").stat().st_size > 10_000
    assert "best baseline on seed 1: pd-ilc" in doc
    assert sorted(p.name for p in (out / "data" / "csv").iterdir()) == [
        f"rig-realistic-{law}-trial{k}.csv" for law in ("pd-ilc", "rcilc") for k in (1, 3)]
    # exact u_r against pmilc-sim's own feasibility report (printed with 4 significant digits)
    m = re.search(r"exact tracking needs P in \[([-0-9.e+]+), ([-0-9.e+]+)\] Pa", report)
    u = compare_laws.read_scenario(RIG).u_r
    assert m, report
    assert u.min() + 1.8e5 == pytest.approx(float(m.group(1)), rel=1e-3)
    assert u.max() + 1.8e5 == pytest.approx(float(m.group(2)), rel=1e-3)


@needs_sim
def test_script_sets_the_seed(tmp_path):
    """compare-rig.sh end to end, 2 trials, seed 2 only, NOILC skipped: the runs carry seed 2."""
    env = {**os.environ, "PMILC_SIM": SIM, "PMILC_PYTHON": sys.executable, "SEEDS": "2",
           "COMPARE_OUT": str(tmp_path / "rig"), "COMPARE_DOC": str(tmp_path / "rig.md")}
    r = subprocess.run([str(ROOT / "scripts" / "compare-rig.sh"), "--skip-noilc", "unused", "2"], env=env,
                       capture_output=True, text=True, timeout=600)  # 120 s timed out under stress-ng (issue 17)
    assert r.returncode == 0, r.stderr
    assert "[16/16]" in r.stdout and "SKIPPED" not in r.stdout
    for sc in ("rig-realistic", "rig-realistic-10kg", "rig-realistic-noload", "rig-realistic-model-error"):
        kept = json.loads((tmp_path / "rig" / "data" / f"{sc}.json").read_text())
        assert {seed for law in kept["runs"].values() for seed in law} == {"2"}
        assert len(kept["runs"]) == 4
    doc = (tmp_path / "rig.md").read_text()
    assert 'SEEDS="2" scripts/compare-rig.sh --skip-noilc unused 2' in doc
    assert all((tmp_path / "rig" / "figures" / "rig-realistic" / n).is_file()
               for n in ("error.png", "violations.png", "tracking.png"))
