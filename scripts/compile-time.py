#!/usr/bin/env python3
"""User CPU seconds of compiling single translation units, as the build would (its compile_commands.json).

  scripts/compile-time.py BUILD_DIR SOURCE_SUFFIX...      e.g. build src/study/runner.cpp

CPU time, not wall time: on a shared host the wall time of a compile measures the host's load, its user
CPU time (far less) the compile's own work. The object goes to a temporary file; the build is untouched.
"""
import json
import os
import resource
import subprocess
import sys
import tempfile


def main() -> int:
    if len(sys.argv) < 3 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    build = sys.argv[1]
    try:
        with open(os.path.join(build, "compile_commands.json"), encoding="utf-8") as f:
            entries = json.load(f)
    except (OSError, ValueError) as e:
        print(f"compile-time: cannot read {build}/compile_commands.json: {e}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        for suffix in sys.argv[2:]:
            hits = [e for e in entries if e["file"].endswith(suffix)]
            if not hits:
                print(f"compile-time: no translation unit ends with {suffix!r} in {build}", file=sys.stderr)
                return 2
            e = hits[0]
            cmd = e["command"].split(" -o ")[0] + f" -o {tmp}/tu.o -c {e['file']}"
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
            subprocess.run(cmd, shell=True, cwd=e["directory"], check=True)
            after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
            print(f"{after - before:7.1f} s user  {suffix}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
