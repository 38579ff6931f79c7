#!/bin/sh
# Runs a command inside a private network namespace whose loopback carries multicast
# (lo up, multicast on, 224.0.0.0/4 routed to lo): LCM's udpm://239.255.76.67:7667?ttl=0 works
# between the command's processes and no packet reaches a real network.
# usage: netns-run.sh CMD [ARG…]   (CMD sees PMILC_IN_NETNS=1)
# Exit 77 (ctest SKIP_RETURN_CODE) where unshare -n is refused, 1 if the loopback setup fails,
# else CMD's status. A test script re-executes itself through it with
#   [ "${PMILC_IN_NETNS:-}" = 1 ] || exec "$(dirname "$0")/…/scripts/netns-run.sh" "$0" "$@"
set -u
if ! unshare -n true 2>/dev/null; then
  echo "SKIP: cannot create a network namespace (unshare -n needs CAP_SYS_ADMIN)"
  exit 77
fi
PMILC_IN_NETNS=1 exec unshare -n sh -c '
ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || { echo "netns setup failed"; exit 1; }
exec "$@"' netns-run.sh "$@"
