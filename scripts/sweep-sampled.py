#!/usr/bin/env python3
"""Issue 9's goal table for the product rcilc on the four rig-* scenarios x sensor seeds.

Each run is configs/<scenario>.toml with [sensor] seed and any KEY=VALUE overrides (KEY is a
[controller.sampled] key, or TABLE.KEY for another table), 100 trials of pmilc-sim; prints one
row per run (max|z1| in mm on the true state, violations, barrier breaches from trial 2, TV ratio
= TV(u, last trial) / TV(exact u_r)) and whether every goal holds.

  scripts/sweep-sampled.py [--build DIR] [--only=target,10kg] [--seeds=1,2,3] [--iters=100] \\
      [switch_guard_s=0.03 kappa2=10 estimator.finite_difference.cutoff_Hz=15 ...]

Sweep a parameter:  for g in 0.02 0.03 0.05; do scripts/sweep-sampled.py switch_guard_s=$g; done
"""
import concurrent.futures as cf
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# name: (config, TV of the exact u_r = P_k − P0 of the model over one trial [Pa], docs/control.md)
SCEN = {"target": ("rig-realistic", 6.90e5), "10kg": ("rig-realistic-10kg", 4.76e5),
        "noload": ("rig-realistic-noload", 9.11e5), "moderr": ("rig-realistic-model-error", 6.90e5)}


def patch(text, table, key, val):
    """Set key = val in [table] (replace the line, or add it at the end of the table)."""
    out, cur, done = [], None, False
    for line in text.split("\n"):
        m = re.match(r"\s*\[([^\]]+)\]", line)
        if m:
            if cur == table and not done:
                out.append(f"{key} = {val}")
                done = True
            cur = m.group(1)
        if cur == table and re.match(rf"\s*{re.escape(key)}\s*=", line):
            out.append(f"{key} = {val}")
            done = True
            continue
        out.append(line)
    if not done:
        out += ([] if cur == table else [f"[{table}]"]) + [f"{key} = {val}"]
    return "\n".join(out)


def run(sim, tmp, name, seed, overrides, iters):
    base, tv_ref = SCEN[name]
    text = patch(open(f"{ROOT}/configs/{base}.toml").read(), "sensor", "seed", seed)
    for k, v in overrides.items():
        table, key = k.rsplit(".", 1) if "." in k else ("controller.sampled", k)
        text = patch(text, table, key, v)
    d = tempfile.mkdtemp(prefix=f"{name}-s{seed}-", dir=tmp)
    cfg, js = f"{d}/{base}.toml", f"{d}/out.json"
    open(cfg, "w").write(text)
    r = subprocess.run([sim, "--config", cfg, "--iterations", str(iters), "--json", js, "--quiet"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        return dict(name=name, seed=seed, err=((r.stderr or r.stdout).strip().splitlines() or ["?"])[-1])
    it = json.load(open(js))["iterations"]
    z = [x["max_abs_z1"] * 1e3 for x in it]
    return dict(name=name, seed=seed, z=z, tv=it[-1]["tv_u"] / tv_ref,
                viol=sum(x["constraint_violations"] for x in it),
                br=sum(x["barrier_breaches"] for x in it[1:]))


def row(r):
    if "err" in r:
        return f"{r['name']:7s} s{r['seed']} ERROR {r['err']}"
    z = r["z"]
    at = lambda t: f"{z[t - 1]:.3f}" if len(z) >= t else "-"
    return (f"{r['name']:7s} s{r['seed']} viol={r['viol']:<5d} br2={r['br']:<5d} t1={at(1)} t5={at(5)} "
            f"t10={at(10)} t20={at(20)} t100={at(100)} max10-={max(z[9:] or [0]):.3f} "
            f"max20-={max(z[19:] or [0]):.3f} tv={r['tv']:.2f}")


def misses(r):
    if "err" in r:
        return ["error"]
    n, z, m = r["name"], r["z"], []
    if r["viol"]: m.append("violations")
    if r["br"]: m.append("breaches from trial 2")
    if r["tv"] > 2.5: m.append("TV ratio > 2.5")
    if n == "target" and (z[4] > 0.5 or max(z[19:] or [0]) > 0.15): m.append("z1 goal")
    if n in ("10kg", "noload") and max(z[9:] or [0]) > 0.3: m.append("z1 goal")
    if n == "moderr" and max(z[19:] or [0]) > 0.3: m.append("z1 goal")
    return [f"{n} s{r['seed']}: {x}" for x in m]


def main(argv):
    build, names, seeds, iters, ov = "build", list(SCEN), [1, 2, 3], 100, {}
    args = iter(argv)
    for a in args:
        if a == "--build": build = next(args)
        elif a.startswith("--only="): names = a[7:].split(",")
        elif a.startswith("--seeds="): seeds = [int(x) for x in a[8:].split(",")]
        elif a.startswith("--iters="): iters = int(a[8:])
        elif "=" in a and not a.startswith("-"): k, v = a.split("=", 1); ov[k] = v
        else: print(__doc__); return 2
    sim = os.environ.get("PMILC_SIM", f"{ROOT}/{build}/bin/pmilc-sim")
    with tempfile.TemporaryDirectory(prefix="sweep-sampled-") as tmp, cf.ThreadPoolExecutor(2) as ex:
        rs = list(ex.map(lambda j: run(sim, tmp, j[0], j[1], ov, iters), [(n, s) for n in names for s in seeds]))
    for r in rs:
        print(row(r))
    miss = [m for r in rs for m in misses(r)]
    print("goals: all met" if not miss else "goals missed: " + "; ".join(miss))
    return 0 if not miss else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
