#!/bin/sh
# lcm-record.sh LOG [lcm-logger options…]: LCM's logger, started so that a script can stop it.
# The venv's .venv/bin/lcm-logger is a Python wrapper around the real binary: it ignores SIGINT
# (KeyboardInterrupt → exit 0, the child logger keeps its own copy of the signal only when the
# terminal sends it to the whole group) and SIGTERM kills the wrapper alone while the logger keeps
# recording. This script execs the real lcm-logger binary instead, so its PID is the logger's:
#   scripts/lcm-record.sh run.lcmlog --lcm-url 'udpm://239.255.76.67:7667?ttl=0' & rec=$!
#   …;  kill -INT $rec; wait $rec      # (or kill -TERM): the log is closed, the logger is gone
# Default channel filter: every channel (lcm-logger's); add -c 'PMILC_.*' to narrow it.
set -eu
[ $# -ge 1 ] || { echo "usage: lcm-record.sh LOG [lcm-logger options…]" >&2; exit 2; }
log=$1
shift
root="$(cd "$(dirname "$0")/.." && pwd)"
py="${PMILC_PYTHON:-$root/.venv/bin/python}"
bin="$("$py" -c 'import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), "..", "bin", "lcm-logger")))')" || {
  echo "lcm-record.sh: cannot find lcm-logger through $py (run scripts/setup.sh)" >&2; exit 2; }
exec "$bin" -f "$@" "$log"
