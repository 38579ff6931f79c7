#!/bin/sh
# check_cli.sh EXPECTED_EXIT EXPECTED_STDERR_LINES CMD...  (0 lines = not checked)
want_rc=$1; want_lines=$2; shift 2
err=$("$@" 2>&1 >/dev/null); rc=$?
lines=$(printf '%s' "$err" | grep -c '')
echo "exit $rc, stderr ($lines lines): $err"
[ "$rc" -eq "$want_rc" ] || { echo "FAIL: expected exit $want_rc"; exit 1; }
if [ "$want_lines" -gt 0 ] && [ "$lines" -ne "$want_lines" ]; then echo "FAIL: expected $want_lines stderr line(s)"; exit 1; fi
exit 0
