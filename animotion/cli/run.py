"""`animotion run PATH [--behaviour NAME | --scene NAME] [--driver ...] [--port URL] [--rig RIG.toml] ...`

Runs a behaviour or scene live, starting in the robot's `idle` behaviour (a
`--behaviour` replaces it; with neither option the robot just idles): synthesis here, the motor layer in its own
process (see animotion/cli/live.py). On a terminal it shows what the robot does
(one bar per DOF, the behaviours and their levels, gaze, drive, drives, and a line
of loop statistics), redrawn in place; piped, a plain line and the statistics once
a second. However the run ends, the wheels are brought to 0.
"""
from __future__ import annotations

import click

from animotion.cli import run_hurry
from animotion.cli.common import exit_with, load_program
from animotion.cli.live import check_rate, live_loop, motor_options, resolve_rig, robot_view
from animotion.cli.options import at_most_one_source, behaviour_option, filter_option, path_argument, rate_option, require_source, scene_option, seed_option


@click.command("run")
@path_argument
@behaviour_option("Run this behaviour (default: the robot's idle behaviour).")
@scene_option()
@motor_options
@rate_option
@click.option("--duration", type=float, metavar="SEC", help="Stop after this many seconds (default: scene end or Ctrl-C).")
@seed_option
@filter_option
@click.option("--join", "join_show", metavar="[NAME@]SHOW", help="Follow the show SHOW (`animotion show`) over DDS as robot NAME.")
def command(path: str, behaviour: str | None, scene: str | None, driver: str | None, port: str | None,
            rig_path: str | None, watchdog: float | None, log_path: str | None, rate: float,
            duration: float | None, seed: int, filter_name: str | None, join_show: str | None) -> None:
    """Run a behaviour or a scene live on a robot (the simulated one by default), from its idle behaviour."""
    # a (re)joining robot's start-up runs hurried (from the CLI's first line) up to its first show frame,
    # where show.join undoes it
    hurried = run_hurry(join_show is not None)
    from animotion.runtime.engine import Runtime
    from animotion.runtime.motor.process import MotorProcess
    from animotion.runtime.realtime import LiveHeap, keep_heap

    if join_show is not None and (behaviour is not None or scene is not None):
        raise click.UsageError("--join follows the show's commands: leave out --behaviour and --scene")
    at_most_one_source(behaviour, scene)
    check_rate(rate, duration, watchdog)
    plan, _ = load_program(path)
    if join_show is None and plan.idle_behaviour < 0:
        require_source(plan, behaviour, scene, what=f"{plan.robot or 'the robot'} names no `idle` behaviour: give")
    rig = resolve_rig(plan, rig_path, driver, port, log_path)
    keep_heap()  # freed memory is reused, not faulted in again inside a live frame
    if join_show is not None:  # a show says what to do: animotion/show/, docs/ros2.md
        from animotion.cli.show import join

        if join(plan, join_show, rig, rate=rate, seed=seed, filter_name=filter_name, watchdog=watchdog, duration=duration,
                hurried=hurried):
            exit_with(130)
        return
    runtime = Runtime(plan, rate=rate, seed=seed, scene=scene, behaviour=behaviour, filter=filter_name, idle=True)
    runtime.prime()  # the filter's look-ahead is filled before the motor's watchdog starts counting
    heap = LiveHeap(1.0 / rate).start()  # no garbage collection inside a live frame (realtime.py)
    motor = MotorProcess(rig, rate, watchdog=watchdog)
    motor.start()  # DriverError (e.g. a missing port) is reported by run_guarded
    where = f" on {rig.port}" if rig.port else ""
    playing = scene or behaviour or plan.behaviour_names[plan.idle_behaviour]
    click.echo(f"running {playing} on {rig.driver}{where} at {rate:g} Hz"
               + (f" for {duration:g} s" if duration is not None else "") + "  (Ctrl-C stops)")
    if live_loop(runtime, motor, rate, duration=duration, until_done=scene is not None, view=robot_view(plan), heap=heap):
        exit_with(130)
