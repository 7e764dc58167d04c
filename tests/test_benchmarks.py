"""The benchmark runner knows every benchmark, and each of ours has a quick form.

The benchmarks themselves run in CI's smoke run (`.ci/run`), not here: their
figures depend on the machine's load, so nothing about them is asserted.
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
_spec = importlib.util.spec_from_file_location("benchmarks_run", BENCH / "run.py")
run = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(run)


def test_the_runner_runs_every_benchmark_script():
    scripts = {p.name for p in BENCH.glob("*.py") if 'if __name__ == "__main__"' in p.read_text()} - {"run.py"}
    assert scripts <= set(run.ORDER), f"benchmarks/run.py does not run {sorted(scripts - set(run.ORDER))}"
    assert "files.py" in run.ORDER


@pytest.mark.parametrize("name", ["compile.py", "files.py", "motor.py"])
def test_benchmark_accepts_quick(name):
    out = subprocess.run([sys.executable, str(BENCH / name), "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "--quick" in out.stdout
