"""`animotion plot`: a picture of a behaviour or scene — every DOF, the weights, the events."""
from __future__ import annotations

import os

import click

from animotion.cli.common import load_program
from animotion.cli.options import filter_option, motion_source_options, path_argument, positive, rate_option, require_source, seed_option


@click.command("plot")
@path_argument
@motion_source_options
@click.option("--duration", type=float, required=True, callback=positive, metavar="SEC", help="Seconds to plot.")
@rate_option
@seed_option
@filter_option
@click.option("-o", "--output", required=True, metavar="OUT", help="The picture: OUT.png or OUT.svg (or .pdf).")
def command(path: str, behaviour: str | None, scene: str | None, duration: float, rate: float, seed: int,
            filter_name: str | None, output: str) -> None:
    """Plot PATH's behaviour or scene: one panel per DOF with its limits, behaviour weights, scene events."""
    from animotion.plotting import FORMATS, PlotData, plot

    if os.path.splitext(output)[1].lower() not in FORMATS:
        raise click.UsageError(f"-o {output}: the picture's format comes from its extension: {', '.join(FORMATS)}")
    try:  # fail before rendering when matplotlib is missing
        import matplotlib  # noqa: F401
    except ImportError:
        from animotion.plotting import MissingMatplotlib

        raise MissingMatplotlib() from None
    from animotion.cli.outputs import guard_output
    from animotion.runtime.engine import render

    plan, sources = load_program(path)
    require_source(plan, behaviour, scene)
    guard_output(output, sources)
    r = render(plan, scene=scene, behaviour=behaviour, duration=duration, rate=rate, seed=seed, filter=filter_name)
    what = f"scene {scene}" if scene else f"behaviour {behaviour}"
    title = f"{os.path.basename(path)} — {what}" + (f", filter {filter_name}" if filter_name else "") + (f", seed {seed}" if seed else "")
    written = plot(PlotData.from_render(plan, r, title), output)
    click.echo(f"wrote {written}")
