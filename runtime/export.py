"""Writing renders: CSV (header `t,<dof>,…`, one row per frame) and NPZ.

Both go through `_replacing` — the one place a render file is opened — which
writes a temporary file beside the output and renames it over the output only
when the writer finished, so an error or Ctrl-C never leaves half a file.

NPZ is uncompressed by default: zlib on floating-point motion takes several
times longer than the disk does (an hour at 1 kHz: seconds, not one) for a file
about half the size; `compress=True` opts in.
`dtype="float32"` halves the file; the times `t` stay float64 so that every
frame time stays exact however long the render.
"""
from __future__ import annotations

import contextlib
from pathlib import Path
from typing import IO, Callable, Iterator

import numpy as np

from animotion.files import atomic_open

from .engine import Render

ROWS_PER_WRITE = 16384  # CSV rows formatted and written at a time: bounded memory, steady progress
DTYPES = ("float64", "float32")

Progress = Callable[[int, int], None]  # (rows done, rows in all)


@contextlib.contextmanager
def _replacing(path: str | Path, mode: str) -> Iterator[IO]:
    """An open file that becomes `path` when the block ends without an error."""
    with atomic_open(path, mode, **({} if "b" in mode else {"newline": ""})) as f:
        yield f


def _clean(values: np.ndarray, decimals: int) -> np.ndarray:
    # round, and turn -0.0 into 0.0, so the same motion always prints the same bytes
    return np.round(values, decimals) + 0.0


def write_csv(render: Render, out: IO[str], decimals: int = 9, progress: Progress | None = None) -> None:
    """Stream `render` as CSV to `out`, ROWS_PER_WRITE rows at a time."""
    out.write(",".join(["t", *render.dof_names]) + "\n")
    fmt = ",".join(["%.9g"] + [f"%.{decimals}f"] * len(render.dof_names)) + "\n"
    n = len(render.times)
    for start in range(0, n, ROWS_PER_WRITE):
        stop = min(n, start + ROWS_PER_WRITE)
        chunk = np.column_stack([render.times[start:stop], _clean(render.values[start:stop], decimals)])
        # tolist(): formatting Python floats is several times faster than numpy scalars
        out.write("".join([fmt % tuple(row) for row in chunk.tolist()]))
        if progress is not None:
            progress(stop, n)


def write_csv_file(render: Render, path: str | Path, decimals: int = 9, progress: Progress | None = None) -> None:
    with _replacing(path, "w") as f:
        write_csv(render, f, decimals, progress)


def write_npz(render: Render, path: str | Path, *, compress: bool = False, dtype: str = "float64") -> None:
    """`t`, `values`, `dof_names`, `behaviour_names` and (when rendered) `activations`."""
    if dtype not in DTYPES:
        raise ValueError(f"dtype must be one of {', '.join(DTYPES)}, not {dtype!r}")
    arrays = {
        "t": render.times,
        "values": render.values.astype(dtype, copy=False),
        "dof_names": np.array(render.dof_names),
        "behaviour_names": np.array(render.behaviour_names),
    }
    if render.activations is not None:
        arrays["activations"] = render.activations.astype(dtype, copy=False)
    with _replacing(path, "wb") as f:
        (np.savez_compressed if compress else np.savez)(f, **arrays)
