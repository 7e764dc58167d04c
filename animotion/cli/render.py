"""`animotion render`: a deterministic trace of a behaviour or scene, to CSV or NPZ."""
from __future__ import annotations

import contextlib
import sys
from typing import Callable, Iterator

import click

from animotion.cli.common import load_program
from animotion.cli.options import filter_option, motion_source_options, path_argument, positive, rate_option, require_source, seed_option

BAR_WORK = 2_000_000  # frames x actions (render) or values (CSV) above which a terminal gets a progress bar


@contextlib.contextmanager
def progress_bar(label: str, length: int, show: bool) -> Iterator[Callable[[int, int], None] | None]:
    """A `progress(done, total)` callback drawing a bar on stderr, or None when not shown."""
    if not show:
        yield None
        return
    with click.progressbar(length=length, label=label, file=sys.stderr) as bar:
        done = [0]

        def progress(k: int, total: int) -> None:
            bar.update(k - done[0])
            done[0] = k

        yield progress


@click.command("render")
@path_argument
@motion_source_options
@click.option("--duration", type=float, required=True, callback=positive, metavar="SEC", help="Seconds to render.")
@rate_option
@seed_option
@filter_option
@click.option("--tempo-warp", type=float, default=1.0, show_default=True, callback=positive,
              help="Seconds tempo matching takes to pull an action's phase onto the master clock.")
@click.option("--format", "fmt", type=click.Choice(["csv", "npz"]), default=None, help="Default: from the -o suffix.")
@click.option("--compress/--no-compress", default=False, show_default=True,
              help="NPZ: zlib-compress the arrays (about half the size, several times slower to write).")
@click.option("--dtype", type=click.Choice(["float64", "float32"]), default="float64", show_default=True,
              help="NPZ: the type of `values` and `activations` (`t` stays float64).")
@click.option("-o", "--output", required=True, metavar="OUT", help="Output file ('-' for CSV on stdout).")
def command(path, behaviour, scene, duration, rate, seed, filter_name, tempo_warp, fmt, compress, dtype, output):
    """Render PATH's behaviour or scene: one row per frame, t = i / rate."""
    fmt = fmt or ("npz" if output.endswith(".npz") else "csv")
    if fmt == "npz" and output == "-":
        raise click.UsageError("NPZ needs a file name, not '-'")
    if fmt == "csv" and (compress or dtype != "float64"):
        raise click.UsageError("--compress and --dtype apply to NPZ output (-o FILE.npz or --format npz)")
    from animotion.cli.outputs import guard_output
    from animotion.runtime.engine import Runtime, frame_count
    from animotion.runtime.export import write_csv, write_csv_file, write_npz

    plan, sources = load_program(path)
    require_source(plan, behaviour, scene)
    guard_output(output, sources)
    from animotion.runtime.realtime import keep_heap

    keep_heap()  # each block's temporaries reuse the last one's memory: no page faults a block
    rt = Runtime(plan, rate=rate, seed=seed, scene=scene, behaviour=behaviour, filter=filter_name, tempo_warp=tempo_warp)
    n = frame_count(duration, rate)
    tty = sys.stderr.isatty()
    with progress_bar("rendering", n, tty and n * plan.n_actions > BAR_WORK) as progress:
        result = rt.render_frames(n, progress=progress)
    if fmt == "npz":
        write_npz(result, output, compress=compress, dtype=dtype)
        return
    with progress_bar("writing  ", n, tty and n * plan.n_dofs > BAR_WORK) as progress:
        if output == "-":
            write_csv(result, sys.stdout, progress=progress)
        else:
            write_csv_file(result, output, progress=progress)
