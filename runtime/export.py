"""Writing renders: CSV (header `t,<dof>,…`, one row per frame) and NPZ."""
from __future__ import annotations

from pathlib import Path
from typing import IO

import numpy as np

from animotion.files import atomic_open, atomic_path

from .engine import Render

ROWS_PER_WRITE = 4096


def _clean(values: np.ndarray, decimals: int) -> np.ndarray:
    # round, and turn -0.0 into 0.0, so the same motion always prints the same bytes
    return np.round(values, decimals) + 0.0


def write_csv(render: Render, out: IO[str], decimals: int = 9) -> None:
    out.write(",".join(["t", *render.dof_names]) + "\n")
    fmt = ",".join(["%.9g"] + [f"%.{decimals}f"] * len(render.dof_names)) + "\n"
    table = np.column_stack([render.times, _clean(render.values, decimals)])
    for start in range(0, len(table), ROWS_PER_WRITE):
        out.write("".join(fmt % tuple(row) for row in table[start : start + ROWS_PER_WRITE]))


def write_csv_file(render: Render, path: str | Path, decimals: int = 9) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        write_csv(render, f, decimals)


def write_npz(render: Render, path: str | Path) -> None:
    extra = {} if render.activations is None else {"activations": render.activations}
    with atomic_open(path, "wb") as f:  # a file object: given a name, numpy would append ".npz" to it
        _savez(f, render, extra)


def _savez(f: IO[bytes], render: Render, extra: dict) -> None:
    np.savez_compressed(
        f,
        t=render.times,
        values=render.values,
        dof_names=np.array(render.dof_names),
        behaviour_names=np.array(render.behaviour_names),
        **extra,
    )
