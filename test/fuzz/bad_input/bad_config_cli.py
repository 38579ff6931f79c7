#!/usr/bin/env python3
"""Bad-input catalogue of the pmilc-sim binary (issue 7), config file and CLI flags.

usage: bad_config_cli.py PMILC_SIM GOOD_CONFIG

Each case writes one bad config (a patched copy of GOOD_CONFIG, or a special file) into
a fresh temporary directory and runs pmilc-sim there with --json/--csv pointing inside
it. A case passes only if ALL hold:
  - exit code 2;
  - stderr is exactly one line, naming the key (or the file problem) given below;
  - nothing was written: the directory holds exactly what was there before, unchanged
    (so no JSON, CSV, plot or partial output was started), and the config is untouched.
Prints one line per case; exits 1 if any case fails.
"""
import hashlib
import os
import re
import subprocess
import sys
import tempfile

SIM, GOOD = sys.argv[1], sys.argv[2]
with open(GOOD, encoding="utf-8") as f:
    GOOD_TEXT = f.read()


def patched(old, new):
    """GOOD with the first line that starts with `old` (a key assignment) replaced."""
    pat = re.compile(r"^" + re.escape(old) + r".*$", re.M)
    text, n = pat.subn(new.replace("\\", "\\\\"), GOOD_TEXT, count=1)
    assert n == 1, f"test bug: {old!r} not in {GOOD}"
    return text


def appended_to(section, line):
    """GOOD with `line` added right after the `[section]` header."""
    text, n = re.subn(r"^\[" + re.escape(section) + r"\][^\n]*\n", lambda m: m.group(0) + line + "\n", GOOD_TEXT,
                      count=1, flags=re.M)
    assert n == 1, f"test bug: [{section}] not in {GOOD}"
    return text


# (name, content: str | bytes | "DIR" | None for missing, substring the one stderr line must contain)
CONFIG_CASES = [
    ("wrong type: string for a number", patched("P0_Pa =", 'P0_Pa = "180000"'), "plant.P0_Pa"),
    ("wrong unit: bar spelled in the value", patched("P0_Pa =", 'P0_Pa = "1.8 bar"'), "plant.P0_Pa"),
    ("wrong type: integer for a boolean", patched("pressure_sensor =", "pressure_sensor = 1"), "sensor.pressure_sensor"),
    ("wrong type: float for an integer", patched("delay_ticks =", "delay_ticks = 1.5"), "sensor.delay_ticks"),
    ("out of range: negative integer", patched("delay_ticks =", "delay_ticks = -1"), "sensor.delay_ticks"),
    ("out of range: negative dt", patched("dt_s =", "dt_s = -0.001"), "controller.dt_s"),
    ("out of range: ks1 = 0", patched("ks1 =", "ks1 = 0.0"), "constraints.ks1"),
    ("out of range: P0 above the valve", patched("P0_Pa =", "P0_Pa = 7e5"), "plant.P0_Pa"),
    ("valve max below min", patched("max_Pa =", "max_Pa = -1.0"), "valve.max_Pa"),
    ("kb2 violating (15)", patched("kb2 =", "kb2 = 0.05"), "controller.barrier.kb2"),
    ("kc >= ks", patched("kc1 =", "kc1 = 0.06"), "constraints.kc1"),
    ("negative gain p (16b)", patched("p =", "p = -1e6"), "controller.rcilc.p"),
    ("negative gain Gamma (46)", patched("gamma =", "gamma = -6e6"), "controller.pd_ilc.gamma"),
    ("non-finite gain", patched("q =", "q = nan"), "controller.rcilc.q"),
    ("theta_bar of the wrong length", patched("theta_bar =", "theta_bar = [7000.0]"), "controller.rcilc.theta_bar"),
    ("non-closed reference (1.5 periods in T)", patched("frequency_Hz =", "frequency_Hz = 1.5"), "reference.T_s"),
    ("N*dt != T", patched("dt_s =", "dt_s = 0.0003"), "controller.dt_s"),
    ("combination: load weight and mass", appended_to("plant", "load_mass_kg = 5.0"), "plant.load_mass_kg"),
    ("unknown controller kind", patched("kind = \"rcilc\"", 'kind = "pid"'), "controller.kind"),
    ("unknown key (typo)", appended_to("valve", "lag_sec = 0.1"), "valve.lag_sec"),
    ("unknown section", GOOD_TEXT + "\n[plotting]\ndpi = 100\n", "plotting"),
    ("duplicate key", appended_to("controller.rcilc", "kappa2 = 11.0"), "kappa2"),
    ("syntax error", "[plant\nP0_Pa = 1\n", "(syntax)"),
    ("non-UTF-8 file", b'name = "caf\xe9"\n', "UTF-8"),
    ("empty file", "", "(file)"),
    ("10 MB file", "# " + "x" * (10 * 1024 * 1024) + "\n" + GOOD_TEXT, "(file)"),
    ("a directory", "DIR", "directory"),
    ("missing file", None, "(missing)"),
]

# CLI flags: one line, exit 2, nothing written (the key is the flag).
FLAG_CASES = [
    ("unknown flag", ["--no-such-flag"], "--no-such-flag"),
    ("iterations 0", ["--iterations", "0"], "--iterations"),
    ("iterations not a number", ["--iterations", "many"], "--iterations"),
    ("dt negative", ["--dt", "-0.001"], "--dt"),
    ("dt that breaks N*dt = T", ["--dt", "0.0003"], "--dt"),
    ("controller unknown", ["--controller", "pid"], "controller"),
    ("flag without its value", ["--json"], "--json"),
]


def snapshot(d):
    out = {}
    for root, dirs, files in os.walk(d):
        for name in dirs + files:
            p = os.path.join(root, name)
            rel = os.path.relpath(p, d)
            if os.path.isdir(p):
                out[rel] = "dir"
            else:
                with open(p, "rb") as f:
                    out[rel] = hashlib.sha256(f.read()).hexdigest()
    return out


def run_case(name, content, extra_args, key):
    with tempfile.TemporaryDirectory(prefix="pmilc-bad-") as d:
        cfg = os.path.join(d, "scenario.toml")
        if content == "DIR":
            os.mkdir(cfg)
        elif isinstance(content, bytes):
            open(cfg, "wb").write(content)
        elif content is not None:
            open(cfg, "w", encoding="utf-8").write(content)
        os.mkdir(os.path.join(d, "out"))
        before = snapshot(d)
        args = [SIM, "--config", cfg, "--iterations", "2", "--quiet",
                "--json", os.path.join(d, "out", "m.json"), "--csv", os.path.join(d, "out", "csv")] + extra_args
        if extra_args == ["--json"]:  # the flag must be last to lack its value
            args = [SIM, "--config", cfg, "--quiet", "--json"]
        p = subprocess.run(args, cwd=d, capture_output=True, timeout=120)
        after = snapshot(d)
    err = p.stderr.decode("utf-8", "replace")
    lines = [l for l in err.splitlines() if l.strip()]
    problems = []
    if p.returncode != 2:
        problems.append(f"exit {p.returncode}, expected 2")
    if len(lines) != 1 or not err.endswith("\n") or err.count("\n") != 1:
        problems.append(f"{err.count(chr(10))} stderr lines, expected exactly 1")
    if key not in err:
        problems.append(f"stderr does not name {key!r}")
    if after != before:
        problems.append(f"files changed: {sorted(set(after) ^ set(before)) or 'content'}")
    status = "ok  " if not problems else "FAIL"
    print(f"{status} {name:45s} exit {p.returncode}: {err.strip()[:160]}" + ("" if not problems else "  <- " + "; ".join(problems)))
    return not problems


ok = True
for name, content, key in CONFIG_CASES:
    ok &= run_case("config: " + name, content, [], key)
for name, flags, key in FLAG_CASES:
    ok &= run_case("flag: " + name, GOOD_TEXT, flags, key)
print(f"{len(CONFIG_CASES)} config cases, {len(FLAG_CASES)} flag cases: {'all passed' if ok else 'FAILURES'}")
sys.exit(0 if ok else 1)
