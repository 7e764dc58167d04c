"""`animotion demo [PATH]`: the pet robot's demo scene on the simulated robot, live in the terminal.

It steps a `Runtime` at 30 Hz in real time (or `--speed` times faster), draws
one bar per DOF in place and the behaviours in play, and when the scene has
played writes a plot of exactly the frames it showed. Piped or redirected, it
prints one plain line per second of motion instead. It always ends by itself;
Ctrl-C stops it early, still writes the plot of what was shown, and exits 130.
"""
from __future__ import annotations

import os
import sys
import time

import click

from animotion.cli.common import exit_with, load_program
from animotion.cli.options import RATE, deprecated_alias, positive, seed_option

SETTLE = 3.0  # seconds played after the scene's last event, so the last move completes


@click.command("demo")
@click.argument("path", default="pet.act", required=False, metavar="[PATH]")
@deprecated_alias("--source", "path", "PATH (`animotion demo pet.act`)")
@click.option("--scene", default="demo", show_default=True, metavar="NAME", help="The scene to play.")
@click.option("--speed", type=float, default=1.0, show_default=True, callback=positive,
              help="Play this many times faster than real time.")
@click.option("--no-realtime", is_flag=True, help="Do not wait between frames (as fast as it computes).")
@click.option("--duration", type=float, default=None, callback=positive, metavar="SEC",
              help="Seconds of motion to play [default: the scene, plus 3 s to settle].")
@seed_option
@click.option("-o", "--output", default="demo.png", show_default=True, metavar="OUT",
              help="Where to write the plot of what was played (.png or .svg); '-' for none.")
def command(path: str, scene: str, speed: float, no_realtime: bool, duration: float | None, seed: int, output: str) -> None:
    """Play the demo scene of PATH (default: the pet robot) on the simulated robot, live in the terminal."""
    import numpy as np  # here, not at the top: `animotion --help` imports this module

    from animotion.plotting import FORMATS, merge_events, plan_scene_events
    from animotion.runtime.engine import Runtime, frame_count
    from animotion.terminal_view import LiveView, ProgressLog, format_frame, in_play

    if output != "-" and os.path.splitext(output)[1].lower() not in FORMATS:
        raise click.UsageError(f"-o {output}: the plot's format comes from its extension: {', '.join(FORMATS)}")
    from animotion.cli.outputs import guard_output

    plan, sources = load_program(path)
    guard_output(output, sources)
    rt = Runtime(plan, rate=RATE, seed=seed, scene=scene, idle=True)
    s = plan.index("scene", scene)
    if duration is None:
        duration = float(plan.scene_duration[s]) + SETTLE
    n = frame_count(duration, RATE)
    names = list(plan.dof_names)
    lo = np.where(plan.dof_kind == 1, -1.0, 0.0)
    hi = np.ones(len(names))
    relative = plan.dof_kind == 1
    scene_events = plan_scene_events(plan, scene)
    events = merge_events(scene_events)

    times = np.arange(n) / RATE
    values = np.empty((n, plan.n_dofs))
    activations = np.empty((n, plan.n_behaviours))
    tty = sys.stdout.isatty()
    view = LiveView(sys.stdout) if tty else ProgressLog(sys.stdout)
    redraw_every = max(1, int(round(speed))) if not no_realtime else max(1, n // 300)
    start = time.monotonic()
    last_event = ""
    if not tty:
        click.echo(f"playing {scene!r} of {path}: {duration:g} s of motion at {RATE:g} Hz"
                   + ("" if no_realtime else f", {speed:g}x real time"))
    played = 0
    interrupted = False
    with view:
        try:
            for i in range(n):
                frame = rt.step()
                values[i] = frame
                activations[i] = rt.activations()
                t = float(times[i])
                while events and events[0][0] <= t + 1e-9:
                    last_event = f"at {events[0][0]:g} s: {events[0][1]}"
                    events.pop(0)
                if tty and (i % redraw_every == 0 or i == n - 1):
                    view.draw(format_frame(t, frame, names, lo, hi, relative, in_play(rt.status()),
                                           duration=duration, event=last_event))
                elif not tty:
                    view.maybe_log(t, frame, names, in_play(rt.status()))
                if not no_realtime:
                    wait = start + (i + 1) / (RATE * speed) - time.monotonic()
                    if wait > 0:
                        time.sleep(wait)
                played = i + 1
        except KeyboardInterrupt:  # stop like run and puppet: keep what was shown, exit 130
            interrupted = True
    if interrupted:
        click.echo(f"interrupted: played {played / RATE:g} s of {scene!r} ({played} frames)", err=True)
    else:
        click.echo(f"played {duration:g} s of {scene!r} ({n} frames)")
    if output != "-" and played:
        _write_plot(plan, times[:played], values[:played], activations[:played], scene_events, output,
                    f"{path} — scene {scene}")
    if interrupted:
        exit_with(130)


def _write_plot(plan, times, values, activations, events, output: str, title: str) -> None:
    from animotion.plotting import MissingMatplotlib, PlotData, behaviour_groups, plot

    data = PlotData(
        times=times, values=values, dof_names=list(plan.dof_names), dof_lo=plan.dof_lo, dof_hi=plan.dof_hi,
        dof_rest=plan.dof_rest, dof_relative=plan.dof_kind == 1, activations=activations,
        behaviour_names=list(plan.behaviour_names), events=events, title=title,
        behaviour_groups=behaviour_groups(plan),
    )
    try:
        written = plot(data, output)
    except MissingMatplotlib as e:
        click.echo(f"no plot written: {e}", err=True)
        return
    click.echo(f"wrote {written}")
