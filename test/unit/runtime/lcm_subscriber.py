"""Test helper: subscribe to PMILC_STATE and PMILC_TRIAL with the generated Python
types, touch READY_FILE once subscribed, and exit 0 when the trial summary arrives
with all EXPECTED states in order (1 otherwise, 3 on timeout)."""
import os
import select
import sys
import time

import lcm
from pmilc_lcm import pmilc_state_t, pmilc_trial_t

url, expected, ready_file = sys.argv[1], int(sys.argv[2]), sys.argv[3]
lc = lcm.LCM(url)
ks = []
trial = []
# liblcm hands messages from its receive thread to handle() through a queue of 30 per subscription
# by default: a subscriber starved ≥ 30 ms at 1 kHz lost states the kernel had delivered (issue 17:
# 452 of 500 under stress-ng). The whole run fits in the larger queue.
for sub in (lc.subscribe("PMILC_STATE", lambda ch, data: ks.append(pmilc_state_t.decode(data).k)),
            lc.subscribe("PMILC_TRIAL", lambda ch, data: trial.append(pmilc_trial_t.decode(data)))):
    sub.set_queue_capacity(100_000)
open(ready_file, "w").close()
deadline = time.monotonic() + 20.0
while not trial and time.monotonic() < deadline:
    r, _, _ = select.select([lc.fileno()], [], [], 0.1)
    if r:
        lc.handle()
if not trial:
    print(f"timeout: {len(ks)} states, no trial summary")
    sys.exit(3)
t = trial[0]
ok = ks == list(range(expected)) and t.trial == 1 and t.n == expected and abs(t.max_abs_z1 - 0.0042) == 0.0
print(f"received {len(ks)} of {expected} states in order={ks == list(range(expected))}, trial {t.trial} n={t.n}")
sys.exit(0 if ok else 1)
