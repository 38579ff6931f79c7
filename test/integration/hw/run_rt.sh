#!/bin/sh
# Runs CMD at SCHED_FIFO 80 where this host permits it (chrt), else as it is: hw_e2e's host loop
# stands in for pmilcd's RT thread (the emulator it spawns lowers itself to 70 with --realtime). Under
# load a SCHED_OTHER host loop and node missed their rate and failed every hw_e2e check (issue 17,
# stress-ng --cpu 4 --io 2 --vm 1): the host's verdict, not the backend's.
# usage: run_rt.sh CMD [ARG…]
if [ "${PMILC_TEST_NO_RT:-}" != 1 ] && chrt -f 1 true 2>/dev/null; then exec chrt -f 80 "$@"; fi
exec "$@"
