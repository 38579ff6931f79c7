#!/usr/bin/env bash
# Idempotent setup for a fresh Debian 12 machine (run as root or with sudo).
# Installs only what is missing: Debian packages with apt-get, Python packages
# into the project venv (.venv) from requirements.txt.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

debs=(build-essential cmake ninja-build pkg-config git
      libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev libtomlplusplus-dev libcli11-dev
      libglib2.0-0 iproute2 util-linux python3 python3-venv
      clang libclang-rt-14-dev  # clang 14 + its sanitizer/libFuzzer runtimes: scripts/fuzz.sh
      rt-tests                  # cyclictest: scripts/latency-vs-cyclictest.sh
      stress-ng)                # scripts/stress-{ctest,campaign}.sh, latency-vs-cyclictest.sh --stress, make soak
# Only for make test (PMILC_SETUP_TEST=1), so that make run's first start does not wait for a JDK:
# the jar of the LCM types for lcm-spy / lcm-java and its tests (CMake skips them, one line, without).
if [ "${PMILC_SETUP_TEST:-0}" = 1 ]; then
  debs+=(default-jdk-headless xvfb xauth)
fi

missing=()
for p in "${debs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  sudo_cmd=""; [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# The venv: rebuilt only when requirements.txt or the python package metadata changed.
py="${PMILC_PYTHON:-python3}"
stamp=".venv/.pmilc-stamp"
want="$(cat requirements.txt python/pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: preparing Python venv .venv"
  [ -x .venv/bin/python ] || "$py" -m venv .venv
  .venv/bin/python -m pip install -q --disable-pip-version-check -r requirements.txt
  .venv/bin/python -m pip install -q --disable-pip-version-check --no-deps -e python
  echo "$want" > "$stamp"
fi

# LCM's tools in .venv/bin are pip console-script wrappers: a Python process that runs the real binary
# as its child, so `lcm-logger … & kill $!` ended the wrapper and left the logger recording (and SIGINT,
# ignored in a script's background job, never reached it). Link the ELF binaries in their place, so a
# tool's PID is the tool (every run: a pip reinstall of lcm writes the wrappers again).
lcm_bin="$(.venv/bin/python -c 'import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), "..", "bin")))')"
for tool in "$lcm_bin"/lcm-*; do
  name="$(basename "$tool")"
  [ "$(head -c 4 "$tool" | tr -d '\0')" = "$(printf '\177ELF')" ] || continue  # shell scripts (lcm-spy) find their jar by their own path
  [ "$(readlink .venv/bin/"$name")" = "$tool" ] || ln -sfn "$tool" .venv/bin/"$name"
done
