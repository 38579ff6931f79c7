"""Finds the LCM Python types lcm-gen writes into the build (<build>/python: packages pmilc_lcm
and pmilc_io), so that pmilc-report, pmilc-rig --link lcm, pmilc-export … run from the venv with
no PYTHONPATH. Order: already importable (PYTHONPATH or an install) → $PMILC_BUILD_DIR/python →
<checkout>/build/python → any other <checkout>/build*/python (newest first). The checkout is
where this editable-installed package lives (scripts/setup.sh: pip install -e python)."""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[2]


def candidates() -> list[Path]:
    out = []
    if os.environ.get("PMILC_BUILD_DIR"):
        out.append(Path(os.environ["PMILC_BUILD_DIR"]) / "python")
    out.append(CHECKOUT / "build" / "python")
    others = [p for p in CHECKOUT.glob("build*/python") if p not in out]
    out += sorted(others, key=lambda p: p.stat().st_mtime, reverse=True)
    return out


def import_types(package: str, tool: str):
    """The generated package (e.g. "pmilc_lcm"), or exit 2 with one line naming what to build."""
    try:
        return importlib.import_module(package)
    except ImportError:
        pass
    for d in candidates():
        if (d / package / "__init__.py").is_file():
            sys.path.append(str(d))
            return importlib.import_module(package)
    print(f"{tool}: the generated LCM types ({package}) are not built: run `make run` (or `cmake --build build "
          f"--target pmilcd`), or set PMILC_BUILD_DIR=<build>", file=sys.stderr)
    sys.exit(2)
