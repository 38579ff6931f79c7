#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan+UBSan, coverage-instrumented project
# libraries) in their own build directory and runs each for a bounded time from the
# checked-in corpus (test/fuzz/corpus/<target>/) through ctest (label "fuzz").
#   scripts/fuzz.sh [build-dir] [seconds-per-target]      (defaults: build-fuzz 12: 5 targets ≈ 60 s)
# New interesting inputs land in <build-dir>/test/fuzz/work/<target>/, crashes in
# <build-dir>/test/fuzz/artifacts/; copy a crash into test/fuzz/corpus/<target>/ to make
# it a regression test of the normal build (fuzz_replay.<target>).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build="${1:-build-fuzz}"
secs="${2:-12}"
py="$root/.venv/bin/python"
site="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
if ! command -v clang++ >/dev/null; then
  echo "fuzz: clang++ not found (scripts/setup.sh installs clang and libclang-rt-14-dev)" >&2
  exit 1
fi
# -fsanitize=fuzzer-no-link on every project target (through PMILC_SANITIZE/pmilc_warnings)
# gives libFuzzer coverage feedback from inside the libraries, not only the harness.
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++ -DPMILC_WERROR=ON -DPMILC_FUZZ=ON -DPMILC_FUZZ_SECONDS="$secs" \
  -DPMILC_SANITIZE=fuzzer-no-link,address,undefined -DPMILC_BUILD_BENCH=OFF \
  -Dlcm_DIR="$site/lib/lcm/cmake" -DPMILC_PYTHON="$py" >/dev/null
cmake --build "$build" -j "${JOBS:-$(nproc)}" --target pmilc_fuzz_all
cd "$build" && ctest -L '^fuzz$' --output-on-failure -j "${JOBS:-$(nproc)}"
