#!/usr/bin/env bash
# The main job of `make run`: pmilcd on the simulated PM with configs/default.toml for
# 20 trials, with the live table, recording every PMILC_* channel with lcm-logger.
# Both run inside a private network namespace (no packet leaves it) when the kernel
# allows `unshare -n`; otherwise the daemon runs on memq:// (in-process, no log).
# Leaves: $build/state/learning.state (the learned buffers) and $build/pmilcd.lcmlog.
set -euo pipefail
build="${1:-build}"
if [ ! -x "$build/bin/pmilcd" ]; then
  exec "$build/bin/pmilc-sim" --config configs/paper-sim.toml --iterations 20
fi
url='udpm://239.255.76.67:7667?ttl=0'
log="$build/pmilcd.lcmlog"
# The lcm-logger binary itself (the .venv/bin wrapper does not pass SIGINT on).
logger="$(.venv/bin/python -c 'import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), "..", "bin", "lcm-logger")))')"
if [ "${PMILC_IN_NETNS:-}" != 1 ] && unshare -n true 2>/dev/null; then
  PMILC_IN_NETNS=1 exec unshare -n "$0" "$@"
fi
if [ "${PMILC_IN_NETNS:-}" = 1 ]; then
  ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo
  "$logger" --lcm-url="$url" -c 'PMILC_.*' -f "$log" >/dev/null 2>&1 &
  lpid=$!
  sleep 0.3
  set +e
  "$build/bin/pmilcd" --config configs/default.toml --trials 20 --state-dir "$build/state" --lcm-url "$url"
  rc=$?
  set -e
  sleep 0.3
  kill -INT "$lpid" 2>/dev/null || true
  wait "$lpid" 2>/dev/null || true
  echo "LCM log: $log (channels PMILC_*; replay: lcm-logplayer $log); state: $build/state/learning.state"
  exit $rc
fi
echo "run-main: no network namespace available: LCM on memq:// (in-process), no log recorded" >&2
exec "$build/bin/pmilcd" --config configs/default.toml --trials 20 --state-dir "$build/state" --lcm-url memq://
