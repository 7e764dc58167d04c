"""`animotion show SHOW.act --scene NAME [--name SHOW]`: conduct a show over DDS.

Robots follow it with `animotion run ROBOT --join [NAME@]SHOW` (see `join`
below, which run.py hands off to). DDS settings come from the environment as
in ROS 2: $ROS_DOMAIN_ID and $CYCLONEDDS_URI. `cyclonedds` is the `show`
extra, imported only here. See docs/ros2.md.
"""
from __future__ import annotations

import os
import re
import sys
import threading
import time

import click

from animotion.cli.common import exit_with, load_program
from animotion.diagnostics import AnimotionError
from animotion.show import LEAD  # no DDS: animotion.show's own modules import cyclonedds, its package does not

TRACE_ENV = "ANIMOTION_SHOW_TRACE"  # a directory: each robot writes <name>.csv of its frames (measurement)


MISSING_EXTRA = "shows run on DDS: install the `show` extra (pip install 'animotion[show]')"


def _require_show_extra() -> None:
    """Fail at once, with the fix, where the `show` extra is missing: a lookup, not the import
    (~0.2 s of CPU, which a joining robot makes while its motor process starts)."""
    import importlib.util

    try:
        found = importlib.util.find_spec("cyclonedds") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise AnimotionError(MISSING_EXTRA)


def _import_dds() -> None:
    _require_show_extra()
    try:
        import cyclonedds  # noqa: F401
    except ImportError as e:  # installed, but its C library does not load
        raise AnimotionError(f"{MISSING_EXTRA}: {e}") from None


def _default_name(text: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_]", "_", text) or "show"
    return name if name[0].isalpha() else f"s_{name}"


@click.command("show")
@click.argument("path")
@click.option("--scene", metavar="NAME", help="Play this scene (default: only live commands).")
@click.option("--name", "show_name", metavar="SHOW", help="The show's name robots --join (default: the file's stem).")
@click.option("--duration", type=float, metavar="SEC", help="Stop after this much show time (default: scene end or Ctrl-C).")
@click.option("--lead", type=float, default=LEAD, show_default=True, metavar="SEC",
              help="Live commands act this long after they arrive, so every robot applies them at the same show time.")
@click.option("--start", "start_lead", type=float, default=1.0, show_default=True, metavar="SEC",
              help="Seconds from now to show time 0.")
def command(path: str, scene: str | None, show_name: str | None, duration: float | None, lead: float,
            start_lead: float) -> None:
    """Conduct a show: publish its clock and command log on DDS for robots to follow."""
    if duration is not None and duration < 0:
        raise click.UsageError("--duration must be >= 0")
    if not 0 <= lead <= 10 or not 0 <= start_lead <= 60:
        raise click.UsageError("--lead must be in [0, 10] s and --start in [0, 60] s")
    if scene is None and duration is None:
        click.echo("no --scene: conducting live commands only, until Ctrl-C", err=True)
    plan, _ = load_program(path)
    _import_dds()
    from animotion.show.conductor import Conductor
    from animotion.show.dds import show_topic

    name = show_name or _default_name(os.path.splitext(os.path.basename(path))[0])
    cond = Conductor(plan, name, scene=scene, lead=lead, start_lead=start_lead,
                     warn=lambda m: click.echo(m, err=True))
    click.echo(f"conducting show {name}" + (f", scene {scene}" if scene else "") + f" ({cond.seq} scene commands);"
               f" robots: animotion run ROBOT --join NAME@{name}; live commands on {show_topic(name, 'command')}"
               "  (Ctrl-C stops)")

    def each_second() -> None:
        click.echo(f"show time {cond.show_time():.1f} s, {cond.seq} commands, "
                   f"{', '.join(cond.runtime.current_behaviours()) or 'at rest'}")

    try:
        cond.run(duration=duration, each_second=each_second)
    except KeyboardInterrupt:
        click.echo("interrupted: the robots go idle", err=True)
        exit_with(130)
    click.echo(f"show {name} ended at show time {cond.show_time():.2f} s; the robots go idle")


def join(plan, target: str, rig, *, rate: float, seed: int, filter_name: str | None, watchdog: float | None,
         duration: float | None, hurried=None) -> bool:
    """`animotion run ROBOT --join [NAME@]SHOW`: follow a show. Returns True when interrupted."""
    from animotion.cli import STARTED
    from animotion.runtime.motor.process import MotorProcess
    from animotion.show import check_name
    from animotion.show.trace import sent_path

    marks = {"cli": STARTED, "join": time.monotonic()}  # from the CLI's start: its imports, the plan and the rig
    _require_show_extra()
    robot, _, show = target.rpartition("@")
    robot = check_name(robot or _default_name(plan.robot or "robot"), "robot name")
    check_name(show, "show name")
    trace_dir = os.environ.get(TRACE_ENV)
    trace = os.path.join(trace_dir, f"{robot}.csv") if trace_dir else None
    # The motor process before DDS is imported: cyclonedds' import and participant then overlap the
    # child's start. On Linux it is forked (no interpreter to start: ~40 ms, not the ~0.5 s a spawned one
    # takes) from this thread while the process has no other; elsewhere it is spawned in parallel with DDS
    # starting. Once up, it is fed the rest pose until the robot's loop takes over, so its watchdog sees
    # frames from the start. Its loop sends at the show's frame instants
    # (ShowRobot aligns it); with a trace, it logs its sends.
    fork = sys.platform.startswith("linux")
    motor = MotorProcess(rig, rate, watchdog=watchdog, aligned=True, send_log=sent_path(trace) if trace else None,
                         start_method="fork" if fork else "spawn")
    if fork:
        import animotion.runtime.motor.drivers  # noqa: F401  (imported here, not in the child after the fork)

        motor.launch()  # forked now; its driver opens (wait_ready, below) while DDS starts here
        marks["motor"] = time.monotonic()
    rest = plan.dof_rest.astype(float)
    up, feeding = threading.Event(), threading.Event()
    feeding.set()
    failed: list[BaseException] = []

    def start_and_feed() -> None:
        try:
            motor.wait_ready() if fork else motor.start()
        except BaseException as e:  # DriverError (e.g. a missing port): reported by run_guarded, below
            failed.append(e)
            return
        finally:
            up.set()
        while feeding.is_set():
            motor.send(rest)
            time.sleep(min(0.02, 0.5 / rate))

    starter = threading.Thread(target=start_and_feed, name="motor-start", daemon=True)
    starter.start()
    try:
        _import_dds()  # while the motor process opens its driver
        from animotion.show.robot import ShowRobot

        marks["imports"] = time.monotonic()
        follower = ShowRobot(plan, robot, show, rate=rate, seed=seed, filter=filter_name, trace=trace,
                             say=lambda m: click.echo(m, err=True), marks=marks)
        follower.warm_up(lambda: not up.is_set())  # clock sync and the log arrive while the motor process starts
    except BaseException as e:  # Ctrl-C (130), or DDS failing: the motor process is stopped either way
        feeding.clear()
        starter.join()
        motor.stop()
        if isinstance(e, KeyboardInterrupt):
            return True
        raise
    feeding.clear()
    starter.join()
    if failed:
        raise failed[0]
    where = f" on {rig.port}" if rig.port else ""
    click.echo(f"robot {robot} joining show {show} on {rig.driver}{where} at {rate:g} Hz"
               + (f" for {duration:g} s" if duration is not None else "") + "  (Ctrl-C stops)")
    from animotion.runtime.realtime import LiveHeap

    return follower.run(motor, duration, following=hurried, heap=LiveHeap(1.0 / rate))
