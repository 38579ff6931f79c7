"""Smoke check of pmilc-latency's JSON (ctest bench.latency.smoke): runs the tool briefly and
checks the figures' contract, not their values (a loaded CI host may stall the loop, trip the
supervisor or overrun; none of that is asserted).
usage: check_latency_json.py PMILC_LATENCY CONFIG WORKDIR"""
import json
import pathlib
import subprocess
import sys

exe, config, work = sys.argv[1], sys.argv[2], pathlib.Path(sys.argv[3])
work.mkdir(parents=True, exist_ok=True)
out = work / "latency_smoke.json"
duration_s, period_ns = 1.0, 1_000_000  # configs/default.toml: controller.dt_s = 0.001
r = subprocess.run([exe, "--config", config, "--duration", str(duration_s), "--lcm-url", "memq://", "--no-histogram",
                    "--json", str(out)], capture_output=True, text=True, timeout=60)
print(r.stdout, r.stderr, sep="")
assert r.returncode == 0, f"exit {r.returncode}"
j = json.loads(out.read_text())
for k in ("ticks", "kept", "trials", "overruns", "trips", "published", "dropped", "received", "cpu_per_s",
          "lateness", "compute", "rss_kB", "mlock", "cpu_dma_latency_zero"):
    assert k in j, f"missing key {k}"
# The loop cannot tick more often than its deadlines come: ≤ duration/period (+1 slack for the
# main thread's 100 ms polling past the end).
assert 0 < j["ticks"] <= (j["duration_s"] * 1e9) / period_ns + 1, j["ticks"]
assert j["kept"] == j["ticks"], (j["kept"], j["ticks"])  # capacity covers the run
assert j["published"] + j["dropped"] <= j["ticks"], (j["published"], j["dropped"], j["ticks"])
assert j["received"] == 0 and j["subscriber"] is False  # no --subscriber
for name in ("lateness", "compute"):
    s = j[name]
    q = [s["min_ns"], s["p50_ns"], s["p99_ns"], s["p999_ns"], s["max_ns"]]
    assert q == sorted(q), (name, q)
assert j["compute"]["min_ns"] > 0
assert j["rss_kB"] and all(kb > 0 for _, kb in j["rss_kB"]), j["rss_kB"]
print("bench.latency.smoke: JSON contract holds")
