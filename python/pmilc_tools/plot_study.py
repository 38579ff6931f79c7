"""pmilc-plot: figures of a study run (paper Figs. 3, 4 and 8 style).

    pmilc-plot --json rcilc.json pd-ilc.json --csv-dir runs/csv --out figs/
    pmilc-plot --json study.json --csv paper-sim-rcilc-trial1.csv paper-sim-rcilc-trial8.csv --out figs/

Writes PNGs into --out:
  first_trial_x1.png        x1 of each controller's first recorded trial, x_r1, ±ks1   (Fig. 3a/5a)
  first_trial_x2.png        x2 likewise with x_r2 and ±ks2                             (Fig. 4a/7a)
  max_error_convergence.png max|z1| and max|ż1| per trial, all controllers, kb lines   (Fig. 3b/4b)
  control_<controller>.png  u, u_ilc and the robust part, one panel per recorded trial (Fig. 8)
Options for diverging runs (defaults keep the linear axes): --error-scale log (convergence
figure), --u-scale symlog (control figures, linear within ±--u-linthresh kPa), --show-applied
(also the pressure deviation the valve delivered), --title (prefix of every figure title).
Missing or malformed input: one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display: files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pmilc_tools.study_io import (CSV_CONTROL, EXIT_BAD_INPUT, Study, StudyInputError, Trial,  # noqa: E402, F401
                                  load_study, load_trial, load_trials, run_cli)

DPI = 120


def _constraint_lines(ax, bound: float | None, label: str) -> None:
    if bound is None:
        return
    ax.axhline(bound, color="red", linestyle="--", linewidth=1.0, label=label)
    ax.axhline(-bound, color="red", linestyle="--", linewidth=1.0)


def _title(ax, prefix: str | None, text: str) -> None:
    ax.set_title(f"{prefix}: {text}" if prefix else text)


def apply_u_scale(ax, scale: str, linthresh_kPa: float) -> None:
    """symlog keeps |u| <= linthresh linear (the valve's range is ±600 kPa) and compresses the
    diverging part (|u| ~ 1e13 kPa) logarithmically, so both stay readable on one axes."""
    if scale == "symlog":
        ax.set_yscale("symlog", linthresh=linthresh_kPa)


def _first_trials(trials: list[Trial]) -> list[Trial]:
    first: dict[str, Trial] = {}
    for tr in trials:
        if tr.controller not in first or tr.trial < first[tr.controller].trial:
            first[tr.controller] = tr
    return [first[c] for c in sorted(first)]


def plot_first_trial(trials: list[Trial], state: int, bound: float | None, out: Path,
                     title: str | None = None) -> Path:
    """state 1: x1 [m] with x_r1, ±ks1; state 2: x2 [m/s] with x_r2, ±ks2."""
    col, ref = f"x{state}", f"x_r{state}"
    unit = "m" if state == 1 else "m/s"
    firsts = _first_trials(trials)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ref_tr = firsts[0]
    ax.plot(ref_tr.columns["t"], ref_tr.columns[ref], color="black", linestyle=":", linewidth=1.5,
            label=f"$x_{{r,{state}}}$")
    for tr in firsts:
        ax.plot(tr.columns["t"], tr.columns[col], linewidth=1.2, label=f"{tr.controller} (trial {tr.trial})")
    _constraint_lines(ax, bound, f"$\\pm k_{{s,{state}}}$ = {bound:g} {unit}" if bound else "")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"$x_{state}$ [{unit}]")
    _title(ax, title, f"$x_{state}$ in the first recorded trial")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    path = out / f"first_trial_x{state}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_convergence(studies: list[Study], kb1: float | None, kb2: float | None, out: Path,
                     error_scale: str = "linear", title: str | None = None) -> Path:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for s in studies:
        it = s.iterations["iteration"]
        a1.plot(it, s.iterations["max_abs_z1"], marker="o", markersize=3, label=s.controller)
        a2.plot(it, s.iterations["max_abs_z1dot"], marker="o", markersize=3, label=s.controller)
    if kb1:
        a1.axhline(kb1, color="red", linestyle="--", linewidth=1.0, label=f"$k_{{b,1}}$ = {kb1:g} m")
    if kb2:
        a2.axhline(kb2, color="red", linestyle="--", linewidth=1.0, label=f"$k_{{b,2}}$ = {kb2:g} m/s")
    a1.set_ylabel("max $|z_1|$ [m]")
    a2.set_ylabel("max $|\\dot z_1|$ [m/s]")
    a2.set_xlabel("trial i")
    _title(a1, title, "Maximum tracking error per trial")
    for a in (a1, a2):
        a.grid(True, alpha=0.3, which="both" if error_scale == "log" else "major")
        a.legend(loc="best", fontsize=8)
        if error_scale == "log":
            a.set_yscale("log")  # errors spanning decades (diverging and converging laws together)
        else:
            a.set_ylim(bottom=0.0)
    path = out / "max_error_convergence.png"
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_control(trials: list[Trial], out: Path, u_scale: str = "linear", linthresh_kPa: float = 1000.0,
                 show_applied: bool = False, title: str | None = None) -> list[Path]:
    """Fig. 8: u = u_ilc + u_r per recorded trial of each controller [kPa].
    show_applied adds u_applied = P_applied - P0: the deviation from P0 the valve delivered."""
    paths = []
    by_ctrl: dict[str, list[Trial]] = {}
    for tr in trials:
        if tr.has(*CSV_CONTROL):
            by_ctrl.setdefault(tr.controller, []).append(tr)
    for ctrl, trs in sorted(by_ctrl.items()):
        trs.sort(key=lambda t: t.trial)
        fig, axes = plt.subplots(len(trs), 1, figsize=(8, 3.2 * len(trs)), squeeze=False, sharex=True)
        for ax, tr in zip(axes[:, 0], trs):
            t = tr.columns["t"]
            ax.plot(t, tr.columns["u"] / 1e3, linewidth=1.2, label="$u$")
            ax.plot(t, tr.columns["u_ilc"] / 1e3, linewidth=1.0, linestyle="--", label="$u^{ilc}$")
            ax.plot(t, tr.columns["u_robust"] / 1e3, linewidth=1.0, linestyle=":", label="$u^{r}$ (robust)")
            if show_applied and tr.has("P_cmd", "P_applied"):
                # P0 = P_cmd - u, from ticks with |u| < 1e8 Pa only: where |u| ~ 1e16 Pa the
                # difference has lost P0's digits. No such tick: no applied line.
                ok = np.abs(tr.columns["u"]) < 1e8
                if np.any(ok):
                    p0 = np.median((tr.columns["P_cmd"] - tr.columns["u"])[ok])
                    ax.plot(t, (tr.columns["P_applied"] - p0) / 1e3, linewidth=1.0, color="black", alpha=0.7,
                            label="$u$ applied (valve)")
            apply_u_scale(ax, u_scale, linthresh_kPa)
            ax.set_ylabel("[kPa]" if u_scale == "linear" else f"[kPa], symlog (linear within ±{linthresh_kPa:g})")
            _title(ax, title, f"{ctrl}: control signal, trial {tr.trial}")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        path = out / f"control_{ctrl}.png"
        fig.tight_layout()
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        paths.append(path)
    return paths


def _warn_non_finite(studies: list[Study], trials: list[Trial]) -> None:
    for s in studies:
        for name, v in s.iterations.items():
            if not np.all(np.isfinite(v)):
                print(f"pmilc-plot: warning: {s.path}: non-finite values in '{name}' (gaps in the plot)",
                      file=sys.stderr)
    for tr in trials:
        for name, v in tr.columns.items():
            if not np.all(np.isfinite(v)):
                print(f"pmilc-plot: warning: {tr.path}: non-finite values in column '{name}' (gaps in the plot)",
                      file=sys.stderr)


def run(args: argparse.Namespace) -> list[Path]:
    studies = [load_study(p) for p in args.json]
    names = [s.controller for s in studies]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise StudyInputError(f"controller {sorted(dup)[0]!r} appears in more than one --json file")
    trials = load_trials(args.csv_dir, names) if args.csv_dir else []
    trials += [load_trial(f, names) for f in args.csv or []]
    seen = {(t.controller, t.trial) for t in trials}
    if len(seen) != len(trials):
        raise StudyInputError("the same controller and trial appear in more than one CSV file")
    _warn_non_finite(studies, trials)
    limits: dict[str, float] = {}
    for s in studies:
        for k, v in s.constraints.items():
            limits.setdefault(k, v)
    for k in ("ks1", "ks2", "kb1", "kb2"):
        if getattr(args, k) is not None:
            limits[k] = getattr(args, k)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise StudyInputError(f"{out}: cannot create output directory: {e.strerror}") from None
    written = [plot_convergence(studies, limits.get("kb1"), limits.get("kb2"), out, args.error_scale, args.title)]
    if trials:
        written.append(plot_first_trial(trials, 1, limits.get("ks1"), out, args.title))
        written.append(plot_first_trial(trials, 2, limits.get("ks2"), out, args.title))
        written.extend(plot_control(trials, out, args.u_scale, args.u_linthresh, args.show_applied, args.title))
    return written


def _positive(text: str) -> float:
    v = float(text)
    if not v > 0 or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text}")
    return v


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pmilc-plot", description=__doc__.splitlines()[0])
    ap.add_argument("--json", nargs="+", required=True, metavar="FILE",
                    help="per-controller study JSON from pmilc-sim --json")
    ap.add_argument("--csv-dir", metavar="DIR", help="directory of <controller>_trial<N>.csv from pmilc-sim --csv")
    ap.add_argument("--csv", nargs="+", action="extend", metavar="FILE", help="trial CSV files (repeatable)")
    ap.add_argument("--out", required=True, metavar="DIR", help="directory for the PNG figures")
    for k, what in (("ks1", "state constraint on x1 [m]"), ("ks2", "state constraint on x2 [m/s]"),
                    ("kb1", "error bound on z1 [m]"), ("kb2", "error bound on z2 [m/s]")):
        ap.add_argument(f"--{k}", type=_positive, help=f"{what}; default: from the JSON scenario")
    ap.add_argument("--error-scale", choices=("linear", "log"), default="linear",
                    help="y axes of max_error_convergence.png (default linear, from 0)")
    ap.add_argument("--u-scale", choices=("linear", "symlog"), default="linear",
                    help="y axes of control_*.png; symlog keeps a diverging u (~1e16 Pa) readable")
    ap.add_argument("--u-linthresh", type=_positive, default=1000.0, metavar="KPA",
                    help="linear range ±KPA of --u-scale symlog [kPa] (default 1000)")
    ap.add_argument("--show-applied", action="store_true",
                    help="also plot the u the valve delivered, P_applied - P0 (needs the P_cmd, P_applied columns)")
    ap.add_argument("--title", help="prefix of every figure title, e.g. the scenario name")
    return ap


def main(argv: list[str] | None = None) -> int:
    return run_cli("pmilc-plot", run, build_parser().parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
