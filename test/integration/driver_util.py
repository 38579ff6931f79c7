"""What every pmilcd test driver shares (daemon_cases.py, faults/fault_campaign.py,
security/security_cases.py): one verdict line per check, the ctest skip code, a fresh work dir."""
import os
import shutil
import sys


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def check(cond, msg):
    print(("ok   " if cond else "FAIL ") + msg)
    if not cond:
        sys.exit(1)


def skip(msg):
    print("SKIP:", msg)
    sys.exit(77)  # SKIP_RETURN_CODE of every driver's ctest entry


def fresh_dir(root, name):
    d = os.path.join(root, name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d
