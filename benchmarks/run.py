"""Run every benchmark: `python benchmarks/run.py [--quick]`.

Each benchmark measures its own baseline in the same run and prints ratios.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["compile.py", "runtime.py", "filterbank.py", "motor.py", "show.py"]


def main() -> int:
    args = sys.argv[1:]
    failed = []
    for name in ORDER:
        script = HERE / name
        if not script.exists():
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
