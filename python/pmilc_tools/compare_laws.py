"""pmilc-compare: all laws side by side on the rig scenarios (issue 9), tables and figures.

    pmilc-compare --json runs/*/*/*.json --csv-dir runs/csv --config configs/rig-realistic*.toml \\
        --out docs/results/rig --doc docs/results-rig.md

Input: pmilc-sim --json files (any number of scenarios × laws × sensor-noise seeds; the scenario
name and seed are read from each file), optionally the trial CSVs of one seed (--csv-dir, files
<scenario>-<law>-trial<N>.csv) and the scenario TOMLs (--config) for the exact feed-forward.
Output, per scenario, in --out/figures/<scenario>/:
  error.png       max|z1| per trial, log axis, every law (median of the seeds, band = min..max), goal lines
  violations.png  constraint violations and barrier breaches [ticks] per trial, same layout
  tracking.png    trial 1 and 100 of rcilc and the best baseline: x1 vs x_r1, z1, u vs the exact u_r
plus --out/data/<scenario>.json (per-trial metrics of every run, 6 significant digits), the CSVs the
tracking figure drew (--out/data/csv/) and the Markdown page --doc with the generated tables.
Exact u_r: the pressure deviation P − P0 with which the controller's nominal model (1)/(44) (friction
included, no [plant.model_error]) follows x_r exactly; TV ratio = TV(u, trial 100) / TV(u_r) over one trial.
Missing or malformed input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pmilc_tools.pm_plant import PmParams  # noqa: E402
from pmilc_tools.study_io import (CSV_NAME, EXIT_BAD_INPUT, KNOWN_CONTROLLERS, Study, StudyInputError, Trial,  # noqa: E402, F401
                                  controller_from_stem, load_study, load_trial, run_cli)

DPI = 90                       # the repo carries enough figures: modest resolution
PRODUCT = "rcilc"
LAWS = KNOWN_CONTROLLERS       # table and legend order
COLORS = {"rcilc": "tab:blue", "rcilc-paper": "tab:red", "pd-ilc": "tab:green", "inverse-ilc": "tab:purple",
          "noilc": "tab:orange"}
Z1_TRIALS = (1, 5, 10, 20, 100)
LATE = (20, 100)               # trials of the "no late drift" window
TV_RATIO_MAX = 2.5             # issue 9: TV(u, trial 100) ≤ 2.5 × TV(exact u_r)
KEPT_FIELDS = ("max_abs_z1", "max_abs_z2", "max_abs_x1", "max_abs_x2", "constraint_violations",
               "barrier_breaches", "max_abs_u", "saturated_fraction", "tv_u")
KEPT_CSV_COLUMNS = ("t", "x1", "x_r1", "z1", "u")
DEFAULT_U_RANGE = (-1.8e5, 4.2e5)  # [Pa]: valve 0–6 bar around P0 = 1.8 bar


# ---------------------------------------------------------------- goals of issue 9, per scenario
@dataclass(frozen=True)
class ErrorGoal:
    """max|z1| ≤ bound_m in every trial first..last: issue 9's "by trial n" read as "from trial n on"
    (a transient after trial n, a known ILC failure, fails it). Drawn as a line over those trials."""
    label: str
    bound_m: float
    first: int
    last: int


@dataclass(frozen=True)
class Goals:
    kind: str
    errors: tuple[ErrorGoal, ...]
    breaches: bool = False     # zero barrier breaches from trial 2 on
    tv: bool = False           # TV ratio ≤ TV_RATIO_MAX in trial 100


GOALS = {
    "rig-realistic": Goals("target", (ErrorGoal("z1 t5–100 ≤ 0.5 mm", 5e-4, 5, 100),
                                      ErrorGoal("z1 t20–100 ≤ 0.15 mm", 1.5e-4, 20, 100)),
                           breaches=True, tv=True),
    "rig-realistic-10kg": Goals("Fig. 9 load", (ErrorGoal("z1 t10–100 ≤ 0.3 mm", 3e-4, 10, 100),)),
    "rig-realistic-noload": Goals("Fig. 9 load", (ErrorGoal("z1 t10–100 ≤ 0.3 mm", 3e-4, 10, 100),)),
    "rig-realistic-model-error": Goals("model error", (ErrorGoal("z1 t20–100 ≤ 0.3 mm", 3e-4, 20, 100),)),
}
NO_GOALS = Goals("other", ())  # unknown scenario: only the zero-violation goal


def goals_for(scenario: str) -> Goals:
    return GOALS.get(scenario, NO_GOALS)


# ---------------------------------------------------------------- exact feed-forward u_r
def _sine_reference(ref: dict, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x_r1 [m], x_r2 [m/s], ẋ_r2 [m/s²] at t = k·dt over one trial (as pmilc-sim samples it)."""
    A, off = float(ref.get("amplitude_m", 0.0)), float(ref.get("offset_m", 0.0))
    f, ph = float(ref["frequency_Hz"]), float(ref.get("phase_rad", 0.0))
    T = float(ref.get("T_s", 1.0 / f))
    n = round(T / dt_s)
    w = 2 * math.pi * f
    t = np.arange(n) * dt_s
    return A * np.sin(w * t + ph) + off, A * w * np.cos(w * t + ph), -A * w * w * np.sin(w * t + ph)


def _tracking_pressure(p: PmParams, xs: float, v: float, a: float, inflation: bool, fa: float) -> float:
    """(1) solved for P on the given damping branch, the spring branch consistent with P
    (high first; in the gap K(P) jumps: the threshold pressure), as pmilc-sim's feasibility report."""
    b1, b0 = p.B_inflation if inflation else p.B_deflation
    M = p.mass_kg
    for (k1, k0), high in ((p.K_high, True), (p.K_low, False)):
        den = b1 * v + k1 * xs - p.F[0]
        if den != 0.0:
            P = (p.F[1] - M * p.gravity_mps2 + M * fa - M * a - b0 * v - k0 * xs) / den
            if (P > p.K_threshold_Pa) == high:
                return P
    return p.K_threshold_Pa


@dataclass
class ScenarioModel:
    """What a scenario TOML says about the controller's nominal model: its name, the exact u_r [Pa]
    along one trial (None unless physical plant and sine reference) and the u range the valve can apply [Pa]."""
    name: str
    u_r: np.ndarray | None
    u_range: tuple[float, float]


def read_scenario(config: Path) -> ScenarioModel:
    try:
        doc = tomllib.loads(config.read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise StudyInputError(f"{config}: cannot read TOML: {e}") from None
    plant, ref, valve = doc.get("plant", {}), doc.get("reference", {}), doc.get("valve", {})
    P0 = float(plant.get("P0_Pa", 1.8e5))
    u_range = (float(valve.get("min_Pa", 0.0)) - P0, float(valve.get("max_Pa", 6e5)) - P0)
    u_r = None
    if plant.get("model", "physical") == "physical" and ref.get("kind", "sine") == "sine":
        try:
            u_r = exact_u_r(plant, ref, float(doc.get("controller", {}).get("dt_s", 1e-3)))
        except (KeyError, TypeError, ValueError) as e:
            raise StudyInputError(f"{config}: cannot compute the exact u_r: {e!r}") from None
    return ScenarioModel(str(doc.get("name", config.stem)), u_r, u_range)


def exact_u_r(plant: dict, ref: dict, dt_s: float) -> np.ndarray:
    """u_r[k] = P_k − P0 [Pa] along one trial of the reference (damping branch from the sign of
    P_k − P_{k−1}, periodic, two fixed-point passes, as the feasibility report); [plant.model_error]
    is ignored: u_r is the controller's model's."""
    g = PmParams().gravity_mps2
    mass = float(plant["load_mass_kg"]) if "load_mass_kg" in plant else float(plant.get("load_weight_N", 49.0)) / g
    fr = plant.get("friction", {})
    p = PmParams(mass_kg=mass, P0_Pa=float(plant.get("P0_Pa", 1.8e5)))
    fm, fn = float(fr.get("m", p.friction_m_mps2)), float(fr.get("n", p.friction_n_per_s))
    fs = float(fr.get("sign", p.friction_sign))
    x1, v, a = _sine_reference(ref, dt_s)
    fa = fs * (fm * np.sign(v) + fn * v)  # d(x) of V.B as an acceleration [m/s²]
    xs = p.x0_m + x1
    inflation = np.ones(len(x1), dtype=bool)

    def solve() -> np.ndarray:
        return np.array([_tracking_pressure(p, xs[k], v[k], a[k], inflation[k], fa[k]) for k in range(len(x1))])

    P = solve()
    for _ in range(2):
        last = True
        for k in range(len(P)):
            dP = P[k] - P[k - 1]  # k = 0 wraps to the trial's end (closed reference)
            last = True if dP > 0 else (False if dP < 0 else last)
            inflation[k] = last
        P = solve()
    return P - p.P0_Pa


def total_variation(u: np.ndarray) -> float:
    """Σ_k |u[k] − u[k−1]| within one trial [Pa], as pmilc-sim's tv_u."""
    return float(np.sum(np.abs(np.diff(u))))


# ---------------------------------------------------------------- one run's numbers and verdicts
@dataclass
class RunSummary:
    scenario: str
    law: str
    seed: int
    study: Study
    violations: int = 0
    breaches_from_2: int = 0
    z1: dict[int, float] = field(default_factory=dict)   # trial -> max|z1| [m]
    late_max: float | None = None                        # max over trials LATE [m]
    tv_ratio: float | None = None
    verdicts: list[tuple[str, bool | None]] = field(default_factory=list)

    def trial_values(self, name: str) -> np.ndarray:
        return self.study.iterations.get(name, np.full(len(self.study.iterations["iteration"]), np.nan))


def _at(study: Study, name: str, trial: int) -> float | None:
    it = study.iterations["iteration"]
    hit = np.nonzero(it == trial)[0]
    return float(study.iterations[name][hit[0]]) if hit.size and name in study.iterations else None


def _window_max(study: Study, first: int, last: int) -> float | None:
    """max over trials first..last; None unless the run has them all (a short run cannot pass)."""
    it = study.iterations["iteration"]
    sel = (it >= first) & (it <= last)
    if np.count_nonzero(sel) < last - first + 1:
        return None
    v = study.iterations["max_abs_z1"][sel]
    return float("nan") if np.any(np.isnan(v)) else float(np.max(v))


def _le(value: float | None, bound: float) -> bool | None:
    return None if value is None else bool(value <= bound)  # NaN (diverged) -> False


def summarise(study: Study, tv_exact: float | None) -> RunSummary:
    sc = study.scenario
    s = RunSummary(str(sc.get("name")), study.controller, int(sc["seed"]), study)
    it = study.iterations["iteration"]
    for name in ("constraint_violations", "barrier_breaches"):
        if name not in study.iterations:
            raise StudyInputError(f"{study.path}: iterations lack '{name}'")
    s.violations = int(np.nansum(study.iterations["constraint_violations"]))
    s.breaches_from_2 = int(np.nansum(study.iterations["barrier_breaches"][it >= 2]))
    s.z1 = {k: v for k in Z1_TRIALS if (v := _at(study, "max_abs_z1", k)) is not None}
    s.late_max = _window_max(study, *LATE)
    tv100 = _at(study, "tv_u", 100)
    if tv100 is not None and tv_exact:
        s.tv_ratio = tv100 / tv_exact
    g = goals_for(s.scenario)
    s.verdicts.append(("violations", s.violations == 0 and not np.any(np.isnan(study.iterations["constraint_violations"]))))
    if g.breaches:
        s.verdicts.append(("breaches ≥ 2", s.breaches_from_2 == 0))
    for e in g.errors:
        s.verdicts.append((e.label, _le(_window_max(study, e.first, e.last), e.bound_m)))
    if g.tv:
        s.verdicts.append((f"TV ≤ {TV_RATIO_MAX:g}×", _le(s.tv_ratio, TV_RATIO_MAX)))
    return s


def verdict_text(verdicts: list[tuple[str, bool | None]]) -> str:
    word = {True: "PASS", False: "FAIL", None: "n/a"}
    return ", ".join(f"{label}: {word[ok]}" for label, ok in verdicts)


def all_pass(s: RunSummary) -> bool:
    return all(ok is True for _, ok in s.verdicts)


# ---------------------------------------------------------------- loading
Runs = dict[str, dict[str, dict[int, RunSummary]]]  # scenario -> law -> seed -> summary


def load_runs(paths: list[str], tv_exact: dict[str, float]) -> Runs:
    runs: Runs = {}
    for p in paths:
        st = load_study(p)
        if not isinstance(st.scenario.get("name"), str) or not isinstance(st.scenario.get("seed"), int):
            raise StudyInputError(f"{p}: scenario lacks 'name' or an integer 'seed' (not a pmilc-sim --json file?)")
        s = summarise(st, tv_exact.get(st.scenario["name"]))
        by_seed = runs.setdefault(s.scenario, {}).setdefault(s.law, {})
        if s.seed in by_seed:
            raise StudyInputError(f"{p}: {s.scenario} / {s.law} / seed {s.seed} also in {by_seed[s.seed].study.path}")
        by_seed[s.seed] = s
    return runs


def index_csvs(csv_dir: Path | None) -> dict[tuple[str, str, int], Path]:
    """(scenario, law, trial) -> file, from <scenario>-<law>-trial<N>.csv names; loaded on demand."""
    if csv_dir is None:
        return {}
    if not csv_dir.is_dir():
        raise StudyInputError(f"{csv_dir}: no such directory")
    out = {}
    for f in sorted(csv_dir.iterdir()):
        m = CSV_NAME.match(f.name)
        if not m:
            continue
        stem = m.group("stem")
        law = controller_from_stem(stem)
        if law not in LAWS or len(stem) <= len(law):
            continue
        out[(stem[: -len(law) - 1], law, int(m.group("trial")))] = f
    return out


def tracking_csvs(csvs: dict[tuple[str, str, int], Path], scenario: str, laws: list[str]) -> dict[tuple[str, int], Path]:
    """Trial 1 and the last trial ≤ 100 recorded for every law in `laws`; {} if they have none in common."""
    common = None
    for law in laws:
        ks = {k for (s, lw, k) in csvs if s == scenario and lw == law and k <= 100}
        common = ks if common is None else common & ks
    if not common or 1 not in common or len(common) < 2:
        return {}
    last = max(common)
    return {(law, k): csvs[(scenario, law, k)] for law in laws for k in (1, last)}


def best_baseline(laws: dict[str, dict[int, RunSummary]], seed: int) -> str | None:
    """Fewest violations, then smallest late max|z1| (the final trial's if the run is shorter)."""
    def key(law: str) -> tuple[float, float]:
        s = laws[law][seed]
        late = s.late_max if s.late_max is not None else float(s.study.iterations["max_abs_z1"][-1])
        return (s.violations, late if not math.isnan(late) else math.inf)
    cands = [law for law in LAWS if law != PRODUCT and law in laws and seed in laws[law]]
    return min(cands, key=key) if cands else None


# ---------------------------------------------------------------- figures
def _seed_stack(by_seed: dict[int, RunSummary], name: str) -> tuple[np.ndarray, np.ndarray]:
    """trials, values[seed, trial] (NaN where a seed's run is shorter)."""
    n = max(len(s.study.iterations["iteration"]) for s in by_seed.values())
    trials = np.arange(1, n + 1)
    vals = np.full((len(by_seed), n), np.nan)
    for r, s in enumerate(by_seed.values()):
        v = s.trial_values(name)
        vals[r, : len(v)] = v
    return trials, vals


def _bands(ax, laws: dict[str, dict[int, RunSummary]], name: str, scale: float, floor: float) -> None:
    for law in [lw for lw in LAWS if lw != PRODUCT] + [PRODUCT]:  # the product on top: 0-lines overlap
        if law not in laws:
            continue
        trials, v = _seed_stack(laws[law], name)
        v = np.maximum(v * scale, floor)  # log axes: 0 drawn at the floor
        with np.errstate(all="ignore"):
            med, lo, hi = np.nanmedian(v, axis=0), np.nanmin(v, axis=0), np.nanmax(v, axis=0)
        seeds = ",".join(str(k) for k in sorted(laws[law]))
        ax.plot(trials, med, color=COLORS.get(law), linewidth=2.0 if law == PRODUCT else 1.2,
                label=f"{law} (seeds {seeds})")
        if v.shape[0] > 1:
            ax.fill_between(trials, lo, hi, color=COLORS.get(law), alpha=0.2, linewidth=0)


def plot_error(scenario: str, laws: dict[str, dict[int, RunSummary]], kb1: float | None, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _bands(ax, laws, "max_abs_z1", 1e3, 1e-4)
    for e in goals_for(scenario).errors:
        ax.hlines(e.bound_m * 1e3, e.first, e.last, colors="black", linestyles="-" if e.first == LATE[0] else "--",
                  linewidth=1.4, label=f"goal {e.label}")
    if kb1:
        ax.axhline(kb1 * 1e3, color="red", linestyle=":", linewidth=1.0, label=f"$k_{{b1}}$ = {kb1 * 1e3:g} mm")
    ax.set_yscale("log")
    ax.set_xlabel("trial i")
    ax.set_ylabel("max $|z_1|$ [mm] (true state)")
    ax.set_title(f"{scenario}: max|z1| per trial (line = median of seeds, band = min–max)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    return _save(fig, out / "error.png")


def plot_violations(scenario: str, laws: dict[str, dict[int, RunSummary]], n_ticks: int | None, out: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, name, what in ((axes[0], "constraint_violations", "violations: |x1| ≥ ks1 or |x2| ≥ ks2"),
                           (axes[1], "barrier_breaches", "barrier breaches: |z1| ≥ kb1 or |z2| ≥ kb2")):
        _bands(ax, laws, name, 1.0, 0.0)
        ax.set_yscale("symlog", linthresh=1.0)  # 0 stays visible; counts up to N per trial
        if n_ticks:
            ax.set_ylim(-0.2, n_ticks * 1.5)
        ax.set_ylabel("[ticks per trial]")
        ax.set_title(f"{scenario}: {what}", fontsize=10)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7)
    axes[1].set_xlabel("trial i")
    return _save(fig, out / "violations.png")


def plot_tracking(scenario: str, trials: dict[tuple[str, int], Trial], laws: list[str], u_r: np.ndarray | None,
                  u_range: tuple[float, float], seed: int, out: Path) -> Path:
    """Columns: trial 1 and the last recorded; rows: x1 vs x_r1, z1 (symlog: 0.05 mm and 30 mm on one axis),
    u vs the exact u_r, drawn within u_range [Pa] = what the valve can apply (diverging laws leave it: their
    max|u| is in the legend)."""
    cols = sorted({k for (_, k) in trials})
    fig, axes = plt.subplots(3, len(cols), figsize=(5.5 * len(cols), 8), squeeze=False, sharex=True)
    for c, k in enumerate(cols):
        ax_x, ax_z, ax_u = axes[:, c]
        first = next(tr for (law, kk), tr in trials.items() if kk == k)
        t = first.columns["t"]
        ax_x.plot(t, first.columns["x_r1"] * 1e3, color="black", linestyle=":", linewidth=1.5, label="$x_{r1}$")
        for law in reversed(laws):  # the baseline underneath: a chattering u must not hide rcilc's
            tr = trials.get((law, k))
            if tr is None:
                continue
            kw = dict(color=COLORS.get(law), linewidth=1.0 if law == PRODUCT else 0.7,
                      alpha=1.0 if law == PRODUCT else 0.6, label=law)
            ax_x.plot(tr.columns["t"], tr.columns["x1"] * 1e3, **kw)
            z1 = tr.columns["z1"] if "z1" in tr.columns else tr.columns["x1"] - tr.columns["x_r1"]
            ax_z.plot(tr.columns["t"], z1 * 1e3, **kw)
            if "u" in tr.columns:
                peak = float(np.nanmax(np.abs(tr.columns["u"])))
                outside = peak > max(abs(u_range[0]), abs(u_range[1]))
                ax_u.plot(tr.columns["t"], tr.columns["u"] / 1e3, **{
                    **kw, "label": law + (f" (max|u| = {peak / 1e3:.2g} kPa, off scale)" if outside else "")})
        if u_r is not None and len(u_r) == len(t):
            ax_u.plot(t, u_r / 1e3, color="black", linestyle=":", linewidth=1.5, label="exact $u_r$ (model)")
        ax_z.set_yscale("symlog", linthresh=0.1)  # linear within ±0.1 mm
        ax_u.set_ylim(u_range[0] / 1e3, u_range[1] / 1e3)
        ax_x.set_title(f"{scenario}, seed {seed}: trial {k}", fontsize=10)
        ax_x.set_ylabel("$x_1$ [mm]")
        ax_z.set_ylabel("$z_1 = x_1 - x_{r1}$ [mm] (symlog)")
        ax_u.set_ylabel("u = P − P0 commanded [kPa]")
        ax_u.set_xlabel("t [s]")
        for ax in (ax_x, ax_z, ax_u):
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=7)  # "best" costs seconds on 4000-point lines
    return _save(fig, out / "tracking.png")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


# ---------------------------------------------------------------- data kept beside the figures
def _round(v: float) -> float | None:
    return None if not math.isfinite(v) else float(f"{v:.6g}")


def save_data(scenario: str, laws: dict[str, dict[int, RunSummary]], used_csvs: list[Path], out: Path) -> Path:
    """Per-trial metrics of every run (6 significant digits; null = not finite) and the plotted CSVs."""
    doc = {"scenario": scenario, "fields": list(KEPT_FIELDS), "runs": {}}
    for law, by_seed in laws.items():
        for seed, s in sorted(by_seed.items()):
            doc["runs"].setdefault(law, {})[str(seed)] = {
                f: [_round(float(v)) for v in s.study.iterations[f]] for f in KEPT_FIELDS if f in s.study.iterations}
    path = out / "data" / f"{scenario}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, separators=(",", ":")) + "\n")
    csv_out = out / "data" / "csv"
    csv_out.mkdir(exist_ok=True)
    for src in used_csvs:
        tr = load_trial(src)
        cols = [c for c in KEPT_CSV_COLUMNS if c in tr.columns]
        rows = zip(*(tr.columns[c] for c in cols))
        text = "\n".join([",".join(cols)] + [",".join(f"{v:.6g}" for v in r) for r in rows])
        (csv_out / src.name).write_text(text + "\n")
    return path


# ---------------------------------------------------------------- Markdown
def _mm(v: float | None) -> str:
    if v is None:
        return "—"
    return "nan" if math.isnan(v) else f"{v * 1e3:.3g}"


def _ratio(v: float | None) -> str:
    if v is None:
        return "—"
    return "nan" if math.isnan(v) else (f"{v:.3g}" if v < 1e4 else f"{v:.1e}")


def scenario_table(laws: dict[str, dict[int, RunSummary]]) -> list[str]:
    head = ("| law | seed | violations [ticks] | breaches ≥ 2 [ticks] | z1 t1 [mm] | t5 | t10 | t20 | t100 "
            "| max t20–100 | TV ratio | goal verdicts |")
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for law in LAWS:
        for seed, s in sorted(laws.get(law, {}).items()):
            z = " | ".join(_mm(s.z1.get(k)) for k in Z1_TRIALS)
            lines.append(f"| {law} | {seed} | {s.violations} | {s.breaches_from_2} | {z} | {_mm(s.late_max)} | "
                         f"{_ratio(s.tv_ratio)} | {verdict_text(s.verdicts)} |")
    return lines


def summary_table(runs: Runs) -> list[str]:
    scen = list(runs)
    lines = ["| law | " + " | ".join(scen) + " |", "|---|" + "---|" * len(scen)]
    for law in LAWS:
        cells = []
        for sc in scen:
            by_seed = runs[sc].get(law)
            if not by_seed:
                cells.append("not run")
                continue
            ok = sum(all_pass(s) for s in by_seed.values())
            failed = list(dict.fromkeys(label for s in by_seed.values() for label, v in s.verdicts if v is False))
            cells.append(f"{ok}/{len(by_seed)} seeds" + (f" (fails: {'; '.join(failed)})" if failed else ""))
        lines.append(f"| {law} | " + " | ".join(cells) + " |")
    return lines


def _link(target: Path, doc: Path) -> str:
    return os.path.relpath(target, doc.parent).replace(os.sep, "/")


def write_doc(doc: Path, runs: Runs, figures: dict[str, list[Path]], notes: dict[str, list[str]],
              command: str | None, manifest: str | None) -> None:
    L = ["# Issue 9: every law side by side on the rig scenarios", "",
         "<!-- generated by python/pmilc_tools/compare_laws.py (scripts/compare-rig.sh); edits are overwritten -->", "",
         "All numbers are pmilc-sim's, at 1 kHz, on the **true** plant state: violations = ticks with |x1| ≥ ks1 or",
         "|x2| ≥ ks2 (all trials), breaches ≥ 2 = ticks with |z1| ≥ kb1 or |z2| ≥ kb2 from trial 2 on (z from the true",
         "state; the controller's own z is not in pmilc-sim's JSON), z1 = max|z1| of the trial, max t20–100 over",
         "trials 20..100, TV ratio = TV(u commanded, trial 100) / TV(exact u_r) over one trial, exact u_r = P − P0 with",
         "which the controller's nominal model (1)/(44) follows x_r exactly (no model error). \"—\" = the run has no",
         "such trial; \"n/a\" = the goal needs a trial the run does not have.", "",
         "Goals (issue 9; \"by trial n\" is checked as \"in every trial from n to 100\", so a later transient fails):",
         "every scenario — zero violations in every trial; rig-realistic — zero breaches from trial 2, max|z1| ≤ 0.5 mm",
         "in trials 5–100 and ≤ 0.15 mm in trials 20–100, TV ratio ≤ 2.5; 10 kg / no load — ≤ 0.3 mm in trials",
         "10–100; model error — ≤ 0.3 mm in trials 20–100. The tracking figures show rcilc",
         "against the best baseline (fewest violations, then smallest max|z1| over trials 20–100) on the CSV seed.", "",
         "Issue 14's robustness box (plant off from the model: rcilc, shipped and the gated option, as a table and a",
         "heat map) is in [results-robust.md](results-robust.md) (scripts/robust-box.sh); every law of this page on",
         "rig-realistic's box (rcilc with and without θ̂, rcilc-paper, pd-ilc, inverse-ilc, noilc) in its section",
         "[Every law on the box](results-robust.md#every-law-on-the-box) (scripts/baselines-box.sh).", ""]
    if command:
        L += ["Produced by:", "", "```", command, "```", ""]
    if manifest:
        L += ["```", manifest.strip(), "```", ""]
    L += ["## Summary: goals met (all verdicts PASS), per law and scenario", ""] + summary_table(runs) + [""]
    for sc in runs:
        L += [f"## {sc}", ""]
        L += [f"- {n}" for n in notes.get(sc, [])] + ([""] if notes.get(sc) else [])
        L += scenario_table(runs[sc]) + [""]
        L += [f"![{p.stem}]({_link(p, doc)})" for p in figures.get(sc, [])] + [""]
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text("\n".join(L))


# ---------------------------------------------------------------- driver
def run(args: argparse.Namespace) -> list[Path]:
    models = {m.name: m for m in (read_scenario(Path(c)) for c in args.config or [])}
    tv_exact = {n: total_variation(m.u_r) for n, m in models.items() if m.u_r is not None}
    runs = load_runs(args.json, tv_exact)
    csvs = index_csvs(Path(args.csv_dir) if args.csv_dir else None)
    out = Path(args.out)
    written: list[Path] = []
    figures: dict[str, list[Path]] = {}
    notes: dict[str, list[str]] = {}
    order = [n for n in models if n in runs] + sorted(n for n in runs if n not in models)
    runs = {n: runs[n] for n in order}
    for sc, laws in runs.items():
        fig_dir = out / "figures" / sc
        try:
            fig_dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise StudyInputError(f"{fig_dir}: cannot create output directory: {e.strerror}") from None
        any_run = next(iter(next(iter(laws.values())).values()))
        kb1 = any_run.study.constraints.get("kb1")
        n_ticks = any_run.study.scenario.get("ticks_per_trial")
        missing = [law for law in LAWS if law not in laws]
        note = notes.setdefault(sc, [])
        if missing:
            note.append("not run: " + ", ".join(missing))
        model = models.get(sc, ScenarioModel(sc, None, DEFAULT_U_RANGE))
        if model.u_r is not None:
            note.append(f"TV(exact u_r) = {tv_exact[sc]:.3g} Pa over one trial "
                        f"(u_r in [{model.u_r.min():.4g}, {model.u_r.max():.4g}] Pa)")
        else:
            note.append("no exact u_r (no --config for this scenario, or not a physical plant with a sine reference)")
        figs = [plot_error(sc, laws, kb1, fig_dir), plot_violations(sc, laws, n_ticks, fig_dir)]
        base = best_baseline(laws, args.csv_seed)
        shown = [law for law in (PRODUCT, base) if law]
        chosen = tracking_csvs(csvs, sc, shown)
        if len(shown) == 2 and chosen:
            trials = {key: load_trial(f) for key, f in chosen.items()}
            figs.append(plot_tracking(sc, trials, shown, model.u_r, model.u_range, args.csv_seed, fig_dir))
            note.append(f"best baseline on seed {args.csv_seed}: {base}")
        else:
            note.append(f"no tracking figure: no CSVs of trial 1 and a later trial of {' and '.join(shown)} in --csv-dir")
            chosen = {}
        written += figs + [save_data(sc, laws, sorted(chosen.values()), out)]
        figures[sc] = figs
    manifest = Path(args.manifest).read_text() if args.manifest else None
    write_doc(Path(args.doc), runs, figures, notes, args.command, manifest)
    return written + [Path(args.doc)]


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pmilc-compare", description=__doc__.splitlines()[0])
    ap.add_argument("--json", nargs="+", required=True, metavar="FILE", help="pmilc-sim --json files (any seeds/laws)")
    ap.add_argument("--csv-dir", metavar="DIR", help="<scenario>-<law>-trial<N>.csv of one seed (pmilc-sim --csv)")
    ap.add_argument("--csv-seed", type=int, default=1, help="the seed the CSVs belong to (default 1)")
    ap.add_argument("--config", nargs="+", metavar="TOML", help="scenario files, for the exact u_r and TV ratio")
    ap.add_argument("--out", required=True, metavar="DIR", help="figures/<scenario>/ and data/ go here")
    ap.add_argument("--doc", required=True, metavar="FILE", help="the Markdown page to write")
    ap.add_argument("--command", help="the command line to print in the page")
    ap.add_argument("--manifest", metavar="FILE", help="text (commit, date, binary) to print in the page")
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_cli("pmilc-compare", run, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
