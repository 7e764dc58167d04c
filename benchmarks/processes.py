"""Timing a command as a whole process: median wall and CPU seconds over several runs."""
from __future__ import annotations

import resource
import statistics
import subprocess
import time
from pathlib import Path


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def whole_process(argv: list[str], runs: int, *, warmup: int = 1, cwd: Path | None = None,
                  env: dict[str, str] | None = None) -> tuple[float, float]:
    """Median wall and CPU seconds of `argv` run as a fresh process, after `warmup` uncounted runs.

    Wall time is what a user waits; CPU time is the steadier figure on a shared machine.
    `env`: the process's environment (default: this one's). Raises SystemExit with the command's message when it fails."""
    walls, cpus = [], []
    for i in range(warmup + runs):
        t0, c0 = time.perf_counter(), children_cpu()
        proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=cwd, env=env)
        if proc.returncode not in (0, 1):  # 1: findings (a lint's warnings), still a finished run
            raise SystemExit(f"{' '.join(argv)} failed ({proc.returncode}): {proc.stderr.strip()[-300:]}")
        if i >= warmup:
            walls.append(time.perf_counter() - t0)
            cpus.append(children_cpu() - c0)
    return statistics.median(walls), statistics.median(cpus)
