#!/bin/sh
# lcm-spy through scripts/pmilc-spy.sh on a virtual X server (xvfb-run; SKIP 77 without it), inside a
# private network namespace, while lcm-logplayer plays the recorded log (fixture ecosystem_log):
# lcm-spy must load every LCM type of the jar ("Found N LCM types", N = the .lcm files) and still
# run after the log played, with no exception naming a pmilc type.
# usage: spy_headless.sh SRCDIR BUILDDIR LOG WORKDIR
set -u
[ -n "${PMILC_DEBUG:-}" ] && set -x
command -v xvfb-run >/dev/null || { echo "SKIP: no xvfb-run (Debian package xvfb)"; exit 77; }
[ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/../../scripts/netns-run.sh" "$0" "$@"
src=$1; build=$2; log=$3; work=$4
out="$work/spy.out"
mkdir -p "$work"
want=$(ls "$src"/src/telemetry/lcmtypes/*.lcm "$src"/src/hw/lcmtypes/*.lcm | wc -l)
PMILC_BUILD_DIR="$build" setsid xvfb-run -a "$src/scripts/pmilc-spy.sh" >"$out" 2>&1 &
spy=$!
i=0
until grep -q "Found [0-9]* LCM types" "$out" || [ $i -ge 60 ]; do sleep 0.5; i=$((i + 1)); done
py="${PMILC_PYTHON:-$src/.venv/bin/python}"
player="$("$py" -c 'import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), "..", "bin", "lcm-logplayer")))')"
"$player" -s 4 --lcm-url='udpm://239.255.76.67:7667?ttl=0' "$log" >/dev/null 2>&1
sleep 1
alive=0; kill -0 $spy 2>/dev/null && alive=1
# lcm-spy's Swing shutdown can hang on SIGTERM under Xvfb: its JVM (of our session only) is killed; xvfb-run
# then stops its Xvfb and removes its auth dir itself.
jvm=$(pgrep -s $spy -f lcm.spy.Spy)
[ -n "$jvm" ] && kill -s KILL $jvm
wait $spy 2>/dev/null
cat "$out"
rc=0
grep -q "Found $want LCM types" "$out" && echo "ok   lcm-spy found the jar's $want LCM types" || { echo "FAIL want 'Found $want LCM types'"; rc=1; }
[ $alive = 1 ] && echo "ok   lcm-spy still ran after the log played" || { echo "FAIL lcm-spy exited early"; rc=1; }
if grep -i "exception" "$out" | grep -q pmilc; then echo "FAIL an exception names a pmilc type"; rc=1; else echo "ok   no exception names a pmilc type"; fi
exit $rc
