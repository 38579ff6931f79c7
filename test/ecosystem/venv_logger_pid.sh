#!/bin/sh
# The venv's lcm-logger / lcm-logplayer are LCM's binaries themselves (scripts/setup.sh links them), not
# the pip console-script wrappers: a wrapper's PID is a Python process whose child is the real tool, so
# `lcm-logger … & kill $!` ended the wrapper and left the logger recording (issue 17, session 6 note).
# Checks: $! runs the ELF binary, and SIGTERM to $! leaves no lcm-logger behind. memq://: no network.
# usage: venv_logger_pid.sh VENV_BIN WORKDIR
set -u
bin=$1; work=$2
rm -rf "$work"; mkdir -p "$work"
fail=0
for tool in lcm-logger lcm-logplayer; do
  head -c 4 "$bin/$tool" | grep -q 'ELF' && echo "ok   $bin/$tool is the binary itself" ||
    { echo "FAIL $bin/$tool is not LCM's binary (a wrapper script: $(head -c 40 "$bin/$tool" | head -n 1)); run scripts/setup.sh"; fail=1; }
done
"$bin/lcm-logger" --lcm-url memq:// -q "$work/x.lcmlog" & pid=$!
sleep 0.5
kids=$(ps -o pid= --ppid "$pid" | tr -d ' ')
kill -TERM "$pid"; wait "$pid" 2>/dev/null
sleep 0.2
left=""
for k in $kids; do kill -0 "$k" 2>/dev/null && left="$left $k"; done
if [ -n "$left" ]; then
  echo "FAIL SIGTERM to \$! ($pid) left its child running:$left ($(cat /proc/${left# }/cmdline 2>/dev/null | tr '\0' ' '))"
  for k in $left; do kill -TERM "$k"; done
  fail=1
else
  echo "ok   SIGTERM to \$! ($pid) stopped the logger, no process left (children before: ${kids:-none})"
fi
exit $fail
