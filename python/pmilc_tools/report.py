"""pmilc-report LOG --out DIR: a self-contained HTML (or Markdown) report of a pmilcd LCM log.

Streams the log once with lcm.EventLog (bounded memory: per-trial aggregates, fixed-bin
histograms, and the per-tick signals of the chosen trials only), then writes PNG figures,
CSV exports and report.html / report.md. The generated Python types (pmilc_lcm) are found in
the build (lcm_types.py). See docs/replay.md.
"""
from __future__ import annotations

import argparse
import base64
import csv
import os
import resource
import sys
import time
import tomllib
from dataclasses import dataclass, field

import numpy as np

from .lcm_types import import_types

LATENESS_BIN_US = 5.0       # histogram bin width [µs]
LATENESS_BINS = 400         # 0..2 ms; later wake-ups go to the last (overflow) bin
SIGNALS = ("k", "x_r1", "x_r2", "x1_measured", "x1", "x2", "z1", "z2", "u", "u_ilc", "u_robust",
           "theta_hat_1", "theta_hat_2", "valve_pressure", "barrier_margin1", "barrier_margin2")


def _types():
    t = import_types("pmilc_lcm", "pmilc-report")
    return t.pmilc_state_t, t.pmilc_trial_t, t.pmilc_event_t, t.pmilc_config_t


@dataclass
class TrialAgg:
    ticks: int = 0
    max_abs_z1: float = 0.0
    max_abs_u: float = 0.0
    max_abs_u_ilc: float = 0.0
    max_abs_u_robust: float = 0.0
    min_margin1: float = float("inf")
    min_margin2: float = float("inf")
    tripped: bool = False


@dataclass
class Scan:
    aggs: dict = field(default_factory=dict)        # trial → TrialAgg
    kept: dict = field(default_factory=dict)        # trial → dict of signal lists (chosen trials)
    summaries: list = field(default_factory=list)   # pmilc_trial_t as dicts
    events: list = field(default_factory=list)
    config_text: str = ""
    lateness_hist: np.ndarray = field(default_factory=lambda: np.zeros(LATENESS_BINS, dtype=np.int64))
    states: int = 0
    other: int = 0
    undecodable: int = 0
    other_state_fingerprint: str = ""  # hex of the first STATE message of another pmilc_state_t version
    last_trial: int | None = None


def scan(path: str, prefix: str, chosen: set[int], keep_last: bool) -> Scan:
    import lcm
    pmilc_state_t, pmilc_trial_t, pmilc_event_t, pmilc_config_t = _types()
    s = Scan()
    ch_state, ch_trial, ch_event, ch_config = (prefix + x for x in ("STATE", "TRIAL", "EVENT", "CONFIG"))
    rolling: dict | None = None  # the current trial's signals (candidate for "last")
    rolling_trial = None
    try:
        log = lcm.EventLog(path, "r")
    except (IOError, OSError) as e:
        sys.exit(f"pmilc-report: {path}: cannot open as an LCM log ({e})")
    lat_scale = 1.0 / (LATENESS_BIN_US * 1000.0)
    try:
        for ev in log:
            c = ev.channel
            if c == ch_state:
                try:
                    m = pmilc_state_t.decode(ev.data)
                except ValueError:
                    s.undecodable += 1
                    if not s.other_state_fingerprint and ev.data[:8] != pmilc_state_t._get_packed_fingerprint():
                        s.other_state_fingerprint = ev.data[:8].hex()  # another pmilc_state_t version
                    continue
                s.states += 1
                a = s.aggs.get(m.trial)
                if a is None:
                    a = s.aggs[m.trial] = TrialAgg()
                a.ticks += 1
                a.max_abs_z1 = max(a.max_abs_z1, abs(m.z1))
                a.max_abs_u = max(a.max_abs_u, abs(m.u))
                a.max_abs_u_ilc = max(a.max_abs_u_ilc, abs(m.u_ilc))
                a.max_abs_u_robust = max(a.max_abs_u_robust, abs(m.u_robust))
                a.min_margin1 = min(a.min_margin1, m.barrier_margin1)
                a.min_margin2 = min(a.min_margin2, m.barrier_margin2)
                if m.supervisor_state:
                    a.tripped = True
                b = int(m.lateness_ns * lat_scale)
                s.lateness_hist[min(max(b, 0), LATENESS_BINS - 1)] += 1
                want = m.trial in chosen
                if keep_last and m.trial != rolling_trial:
                    rolling, rolling_trial = {k: [] for k in SIGNALS}, m.trial
                if want and m.trial not in s.kept:
                    s.kept[m.trial] = {k: [] for k in SIGNALS}
                row = (m.k, m.x_r1, m.x_r2, m.x1_measured, m.x1, m.x2, m.z1, m.z2, m.u, m.u_ilc, m.u_robust,
                       m.theta_hat[0], m.theta_hat[1], m.valve_pressure, m.barrier_margin1, m.barrier_margin2)
                for dst in ([s.kept[m.trial]] if want else []) + ([rolling] if keep_last and not want else []):
                    for k, v in zip(SIGNALS, row):
                        dst[k].append(v)
                s.last_trial = m.trial
            elif c == ch_trial:
                try:
                    t = pmilc_trial_t.decode(ev.data)
                except ValueError:
                    s.undecodable += 1
                    continue
                row = {}
                for k in t.__slots__:  # array fields (θ̂'s fit: K, B, lag) as one CSV column per element
                    v = getattr(t, k)
                    if isinstance(v, (list, tuple)):
                        row.update({f"{k}_{i}": x for i, x in enumerate(v)})
                    else:
                        row[k] = v
                s.summaries.append(row)
            elif c == ch_event:
                try:
                    e = pmilc_event_t.decode(ev.data)
                except ValueError:
                    s.undecodable += 1
                    continue
                s.events.append({"log_utime": ev.timestamp, "trial": e.trial, "k": e.k, "severity": e.severity,
                                 "reason": e.reason, "text": e.text, "history_ticks": e.n_states})
            elif c == ch_config:
                try:
                    s.config_text = s.config_text or pmilc_config_t.decode(ev.data).text
                except ValueError:
                    s.undecodable += 1
            elif c.startswith(prefix):
                pass  # BUFFERS, COMMAND: not plotted
            else:
                s.other += 1  # LCM_SELF_TEST, other programs
    except (IOError, OSError, ValueError) as e:
        print(f"pmilc-report: {path}: read stopped ({e}); a truncated last event is ignored", file=sys.stderr)
    if keep_last and rolling_trial is not None and rolling_trial not in s.kept:
        s.kept[rolling_trial] = rolling
    return s


def _limits(config_text: str) -> dict:
    out = {"ks1": None, "ks2": None, "kb1": None, "kb2": None}
    if not config_text:
        return out
    try:
        t = tomllib.loads(config_text)
    except tomllib.TOMLDecodeError:
        return out
    out["ks1"] = t.get("constraints", {}).get("ks1")
    out["ks2"] = t.get("constraints", {}).get("ks2")
    # [controller.barrier] (issue 16); an old config has kb1, kb2 in [controller.rcilc]
    ctl = t.get("controller", {})
    for k in ("kb1", "kb2"):
        out[k] = ctl.get("barrier", {}).get(k, ctl.get("rcilc", {}).get(k))
    return out


def figures(s: Scan, out: str, lim: dict, dt: float) -> list[tuple[str, str]]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator
    figs = []

    def trial_axis(ax):  # trials are whole numbers: no 2.5 ticks
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))

    def save(fig, name, caption):
        p = os.path.join(out, name)
        fig.tight_layout()
        fig.savefig(p, dpi=100)
        plt.close(fig)
        figs.append((name, caption))

    kept = sorted(s.kept)
    fig, ax = plt.subplots(figsize=(8, 4))
    for tr in kept:
        d = s.kept[tr]
        t = np.asarray(d["k"]) * dt
        ax.plot(t, np.asarray(d["x1"]) * 1e3, label=f"x1, trial {tr}")
    if kept:
        d = s.kept[kept[-1]]
        t = np.asarray(d["k"]) * dt
        xr = np.asarray(d["x_r1"]) * 1e3
        ax.plot(t, xr, "k--", label="reference x_r1")
        if lim["kb1"]:
            ax.fill_between(t, xr - lim["kb1"] * 1e3, xr + lim["kb1"] * 1e3, color="0.9", label="barrier ±kb1 (14)")
    if lim["ks1"]:
        for sgn in (1, -1):
            ax.axhline(sgn * lim["ks1"] * 1e3, color="r", lw=1, label="constraint ±ks1 (9)" if sgn > 0 else None)
    ax.set_xlabel("t in trial [s]"); ax.set_ylabel("position x1 [mm]"); ax.legend(fontsize=7); ax.grid(alpha=0.3)
    save(fig, "trajectory.png", "Position of the chosen trials against the reference, barrier band and constraints")

    # The tracking error itself: at the trajectory's 30 mm scale a 0.03 mm error is invisible.
    fig, ax = plt.subplots(figsize=(8, 4))
    for tr in kept:
        d = s.kept[tr]
        ax.plot(np.asarray(d["k"]) * dt, np.asarray(d["z1"]) * 1e3, lw=1, label=f"z1, trial {tr}")
    if lim["kb1"]:
        ax.axhspan(-lim["kb1"] * 1e3, lim["kb1"] * 1e3, color="0.92", zorder=0, label="barrier ±kb1 (14)")
        for sgn in (1, -1):
            ax.axhline(sgn * lim["kb1"] * 1e3, color="tab:red", lw=0.8, ls="--")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("t in trial [s]"); ax.set_ylabel("tracking error z1 = x1 − x_r1 [mm]")
    ax.legend(fontsize=7); ax.grid(alpha=0.3)
    save(fig, "error.png", "Tracking error z1(t) of the chosen trials, with the barrier band ±kb1")

    trials = sorted(s.aggs)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.semilogy(trials, [max(s.aggs[t].max_abs_z1, 1e-12) for t in trials], "o-", ms=3)
    ax.set_xlabel("trial i"); ax.set_ylabel("max |z1| [m]"); ax.grid(alpha=0.3, which="both"); trial_axis(ax)
    save(fig, "convergence.png", "Max tracking error per trial (learning convergence)")

    # u ≈ u_ilc once learned: u drawn wide and pale under a thin dashed u_ilc (both visible), and
    # u_robust (a small correction) in its own panel on its own scale.
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, height_ratios=(2, 1))
    if kept:
        d = s.kept[kept[-1]]
        t = np.asarray(d["k"]) * dt
        ax.plot(t, np.asarray(d["u"]) * 1e-5, lw=4, alpha=0.35, color="tab:blue", label="u (16)")
        ax.plot(t, np.asarray(d["u_ilc"]) * 1e-5, lw=1.2, ls="--", color="tab:orange", label="u_ilc (16b)")
        ax2.plot(t, np.asarray(d["u_robust"]) * 1e-5, lw=1, color="tab:green", label="u_robust (16a)")
        ax.set_title(f"trial {kept[-1]}")
    ax.set_ylabel("pressure deviation [bar]"); ax.legend(fontsize=8); ax.grid(alpha=0.3)
    ax2.set_xlabel("t in trial [s]"); ax2.set_ylabel("u_robust [bar]"); ax2.legend(fontsize=8); ax2.grid(alpha=0.3)
    save(fig, "control.png", "Control signal decomposition: u = u_ilc + u_robust (u_robust on its own scale)")

    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(trials, [s.aggs[t].min_margin1 for t in trials], "o-", ms=3, label="min 1 − |z1|/kb1")
    ax.plot(trials, [s.aggs[t].min_margin2 for t in trials], "s-", ms=3, label="min 1 − |z2|/kb2")
    ax.axhline(0, color="r", lw=1, label="breach")
    ax.set_xlabel("trial i"); ax.set_ylabel("barrier margin [1]"); ax.legend(fontsize=8); ax.grid(alpha=0.3); trial_axis(ax)
    save(fig, "barrier.png", "Smallest barrier margin per trial (≤ 0: barrier breached)")

    fig, ax = plt.subplots(figsize=(8, 3.5))
    edges = np.arange(LATENESS_BINS) * LATENESS_BIN_US
    nz = np.nonzero(s.lateness_hist)[0]
    hi = (nz[-1] + 2) if len(nz) else 10
    ax.bar(edges[:hi], s.lateness_hist[:hi], width=LATENESS_BIN_US, align="edge")
    ax.set_yscale("log"); ax.set_xlabel(f"wake-up lateness [µs] (last bin ≥ {edges[-1]:.0f} µs)"); ax.set_ylabel("ticks")
    save(fig, "lateness.png", "Wake-up lateness histogram (all ticks)")

    fig, ax = plt.subplots(figsize=(8, 3))
    if s.events:
        for sev, col in ((0, "tab:blue"), (1, "tab:orange"), (2, "tab:red")):
            e = [x for x in s.events if x["severity"] == sev]
            ax.scatter([x["trial"] for x in e], [x["reason"] for x in e], color=col,
                       label=("info", "warning", "trip")[sev])
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no supervisor events", ha="center", transform=ax.transAxes)
    ax.set_xlabel("trial i"); ax.set_ylabel("reason code"); ax.grid(alpha=0.3); trial_axis(ax)
    save(fig, "events.png", "Supervisor and daemon events (reason codes of pmilc_event_t)")
    return figs


def write_csvs(s: Scan, out: str) -> list[str]:
    files = []
    p = os.path.join(out, "trials.csv")
    with open(p, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trial", "ticks", "max_abs_z1", "max_abs_u", "max_abs_u_ilc", "max_abs_u_robust",
                    "min_barrier_margin1", "min_barrier_margin2", "tripped"])
        for t in sorted(s.aggs):
            a = s.aggs[t]
            w.writerow([t, a.ticks, repr(a.max_abs_z1), repr(a.max_abs_u), repr(a.max_abs_u_ilc),
                        repr(a.max_abs_u_robust), repr(a.min_margin1), repr(a.min_margin2), int(a.tripped)])
    files.append(p)
    if s.summaries:
        p = os.path.join(out, "trial_summaries.csv")
        with open(p, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(s.summaries[0]))
            w.writeheader()
            w.writerows(s.summaries)
        files.append(p)
    p = os.path.join(out, "events.csv")
    with open(p, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["log_utime", "trial", "k", "severity", "reason", "text", "history_ticks"])
        w.writeheader()
        w.writerows(s.events)
    files.append(p)
    for tr, d in sorted(s.kept.items()):
        p = os.path.join(out, f"trial{tr}.csv")
        with open(p, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(SIGNALS)
            w.writerows(zip(*(d[k] for k in SIGNALS)))
        files.append(p)
    return files


def write_report(s: Scan, out: str, figs, csvs, log: str, fmt: str) -> str:
    rows = "".join(f"<tr><td>{t}</td><td>{a.ticks}</td><td>{a.max_abs_z1:.4e}</td><td>{a.max_abs_u:.4e}</td>"
                   f"<td>{a.min_margin1:.3f}</td><td>{'yes' if a.tripped else ''}</td></tr>" for t, a in sorted(s.aggs.items()))
    if fmt == "md":
        lines = [f"# pmilc run report: {os.path.basename(log)}", "",
                 f"{s.states} per-tick states, {len(s.aggs)} trials, {len(s.events)} events.", ""]
        for name, cap in figs:
            lines += [f"![{cap}]({name})", "", f"*{cap}*", ""]
        lines += ["| trial | ticks | max abs z1 [m] | max abs u [Pa] | min margin1 | tripped |", "|---|---|---|---|---|---|"]
        lines += [f"| {t} | {a.ticks} | {a.max_abs_z1:.4e} | {a.max_abs_u:.4e} | {a.min_margin1:.3f} | {'yes' if a.tripped else ''} |"
                  for t, a in sorted(s.aggs.items())]
        lines += ["", "CSV: " + ", ".join(os.path.basename(c) for c in csvs)]
        p = os.path.join(out, "report.md")
        with open(p, "w") as f:
            f.write("\n".join(lines) + "\n")
        return p
    imgs = ""
    for name, cap in figs:
        with open(os.path.join(out, name), "rb") as f:
            b64 = base64.b64encode(f.read()).decode()
        imgs += f'<figure><img src="data:image/png;base64,{b64}" alt="{cap}"><figcaption>{cap}</figcaption></figure>\n'
    import html
    ev = "".join(f"<tr><td>{e['trial']}</td><td>{e['k']}</td><td>{e['severity']}</td><td>{e['reason']}</td>"
                 f"<td>{html.escape(e['text'])}</td></tr>" for e in s.events)
    doc = f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>pmilc report: {html.escape(os.path.basename(log))}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px}}img{{max-width:100%}}</style>
</head><body><h1>pmilc run report</h1><p>Log <code>{html.escape(log)}</code>: {s.states} per-tick states, {len(s.aggs)} trials,
{len(s.events)} events, {s.other} messages on other channels skipped.</p>
{imgs}<h2>Trials</h2><table><tr><th>trial</th><th>ticks</th><th>max |z1| [m]</th><th>max |u| [Pa]</th><th>min margin1</th><th>tripped</th></tr>{rows}</table>
<h2>Events</h2><table><tr><th>trial</th><th>k</th><th>severity</th><th>reason</th><th>text</th></tr>{ev}</table>
<h2>CSV exports</h2><ul>{''.join(f'<li>{os.path.basename(c)}</li>' for c in csvs)}</ul>
<h2>Config</h2><pre>{html.escape(s.config_text)}</pre></body></html>
"""
    p = os.path.join(out, "report.html")
    with open(p, "w") as f:
        f.write(doc)
    return p


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="pmilc-report", description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--trials", default="first,last", help="trials to plot per tick: comma list of numbers, first, last")
    ap.add_argument("--prefix", default="PMILC_")
    ap.add_argument("--format", choices=("html", "md"), default="html")
    ap.add_argument("--dt", type=float, default=None, help="tick period [s] (default: from the logged config, else 1e-3)")
    a = ap.parse_args(argv)
    t0 = time.monotonic()
    spec = [x.strip() for x in a.trials.split(",") if x.strip()]
    chosen = {int(x) for x in spec if x.isdigit()}
    keep_last = "last" in spec
    if "first" in spec:
        # The first trial in the log is unknown before reading: peek at the first STATE.
        import lcm
        st = _types()[0]
        for ev in lcm.EventLog(a.log, "r"):
            if ev.channel == a.prefix + "STATE":
                try:
                    chosen.add(st.decode(ev.data).trial)
                except ValueError:  # another pmilc_state_t version: scan() below says so
                    pass
                break
    s = scan(a.log, a.prefix, chosen, keep_last)
    if s.states == 0 and s.other_state_fingerprint:
        sys.exit(f"pmilc-report: {a.log}: {a.prefix}STATE: messages of another pmilc_state_t version (fingerprint "
                 f"0x{s.other_state_fingerprint}, this pmilc-report reads "
                 f"0x{_types()[0]._get_packed_fingerprint().hex()}): recorded by an older (or newer) pmilcd")
    if s.states == 0:
        sys.exit(f"pmilc-report: {a.log}: no {a.prefix}STATE messages")
    os.makedirs(a.out, exist_ok=True)
    dt = a.dt
    if dt is None:
        try:
            dt = float(tomllib.loads(s.config_text).get("controller", {}).get("dt_s", 1e-3)) if s.config_text else 1e-3
        except tomllib.TOMLDecodeError:
            dt = 1e-3
    figs = figures(s, a.out, _limits(s.config_text), dt)
    csvs = write_csvs(s, a.out)
    rep = write_report(s, a.out, figs, csvs, a.log, a.format)
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"pmilc-report: {rep}: {s.states} states, {len(s.aggs)} trials in {time.monotonic() - t0:.1f} s, "
          f"peak RSS {rss_mb:.0f} MB", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
