"""Run every benchmark: `python benchmarks/run.py [--quick]`.

Each benchmark measures its own baseline in the same run and prints each
figure beside its goal with a ratio. `--quick` runs each in its quick form (a
smoke run: it must finish; its figures are noisy). Arguments are passed on to
every benchmark, so each accepts `--quick`. Exit status 1 if any benchmark failed.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["compile.py", "files.py", "runtime.py", "filterbank.py", "motor.py", "lsp.py", "export.py", "catch_up.py", "show.py",
         "keyframes.py"]


def main() -> int:
    args = sys.argv[1:]
    failed = []
    for name in ORDER:
        script = HERE / name
        if not script.exists():
            print(f"\n=== {name}: missing ===", flush=True)
            failed.append(name)
            continue
        print(f"\n=== {name} ===", flush=True)
        rc = subprocess.call([sys.executable, str(script), *args])
        if rc:
            failed.append(name)
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
