#!/bin/sh
# pmilc-spy.sh [lcm-spy options…]: lcm-spy with the jar of every pmilc LCM type on its class path
# (<build>/java/pmilc_lcmtypes.jar, built with the project where a JDK exists), so it decodes and
# plots every PMILC_* / PMILC_IO_* field, on pmilcd's URL. When a pmilcd runs in another network
# namespace (`make run`'s), lcm-spy joins that namespace (nsenter; needs root, as make run does).
# Environment: PMILC_BUILD_DIR (default <checkout>/build), PMILC_LCM_URL (default the daemon's
# udpm://239.255.76.67:7667?ttl=0). `make spy` = this after building the jar.
set -eu
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${PMILC_BUILD_DIR:-$root/build}"
jar="$build/java/pmilc_lcmtypes.jar"
url="${PMILC_LCM_URL:-udpm://239.255.76.67:7667?ttl=0}"
[ -f "$jar" ] || { echo "pmilc-spy: $jar is not built (cmake --build $build --target pmilc_lcm_jar; needs a JDK)" >&2; exit 2; }
py="${PMILC_PYTHON:-$root/.venv/bin/python}"
spy="$("$py" -c 'import lcm, os; print(os.path.realpath(os.path.join(os.path.dirname(lcm.__file__), "..", "bin", "lcm-spy")))')"
enter=""
# The pmilcd of this checkout (make run starts it from here), else the first one running.
pid=""
for p in $(pgrep -x pmilcd || true); do
  [ -z "$pid" ] && pid=$p
  if [ "$(readlink "/proc/$p/cwd" 2>/dev/null)" = "$root" ]; then pid=$p; break; fi
done
if [ -n "$pid" ] && [ "$(readlink "/proc/$pid/ns/net" 2>/dev/null)" != "$(readlink /proc/self/ns/net)" ]; then
  enter="nsenter --net=/proc/$pid/ns/net"
  echo "pmilc-spy: joining the network namespace of pmilcd (pid $pid)" >&2
fi
CLASSPATH="$jar${CLASSPATH:+:$CLASSPATH}"
export CLASSPATH
# shellcheck disable=SC2086  # $enter is empty or a command with its arguments
exec $enter "$spy" --lcm-url="$url" "$@"
