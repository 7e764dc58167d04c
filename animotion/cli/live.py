"""What `run` and `puppet` share: choosing the rig, and the live synthesis loop.

Synthesis runs in this process at the frame rate on absolute deadlines; the
motor layer runs in its own process (runtime/motor/process.py) with its
watchdog. However the loop ends, the motor process is asked to stop, which
ramps the wheels to 0 within their limits and sends a final frame with every
relative DOF at 0.
"""
from __future__ import annotations

import math
import time
from typing import Callable

import click

from animotion.diagnostics import DriverError


class DriverChoice(click.Choice):
    """The drivers of runtime/motor/drivers/__init__.py, read when first needed (so
    `animotion --help` loads no runtime)."""

    def __init__(self) -> None:
        self.case_sensitive = True

    @property
    def choices(self) -> tuple[str, ...]:  # type: ignore[override]
        from animotion.runtime.motor.drivers import DRIVERS

        return tuple(DRIVERS)


def motor_options(f):
    """--driver, --port, --rig, --watchdog, --log."""
    for opt in reversed([
        click.option("--driver", type=DriverChoice(), help="Motor driver (default: the rig's, else sim)."),
        click.option("--port", metavar="URL", help="Serial port or pyserial URL (overrides the rig's `port`)."),
        click.option("--rig", "rig_path", metavar="RIG.toml", help="Rig file: channels, calibration, limits."),
        click.option("--watchdog", type=float, metavar="SEC", help="Frame age that trips the watchdog (default: the rig's, 0.1)."),
        click.option("--log", "log_path", metavar="CSV", help="sim driver: log every command to this CSV file."),
    ]):
        f = opt(f)
    return f


def check_rate(rate: float, duration: float | None, watchdog: float | None) -> None:
    if not rate > 0 or rate > 5000:
        raise click.UsageError("--rate must be in (0, 5000] Hz")
    if duration is not None and duration < 0:
        raise click.UsageError("--duration must be >= 0")
    if watchdog is not None and not watchdog > 0:
        raise click.UsageError("--watchdog must be > 0 seconds")


def resolve_rig(plan, rig_path: str | None, driver: str | None, port: str | None, log_path: str | None):
    from animotion.runtime.motor.rig import default_rig, load_rig

    if rig_path is not None:
        rig = load_rig(rig_path, plan)
        if driver is not None and driver != rig.driver:
            raise click.UsageError(f"--driver {driver} contradicts the rig's driver = {rig.driver!r} ({rig_path})")
    elif driver not in (None, "sim"):
        raise click.UsageError(f"--driver {driver} needs --rig RIG.toml: channels and calibration are per robot "
                               "(see docs/rigs.md and examples/rigs/)")
    else:
        rig = default_rig(plan)
    rig = rig.with_overrides(port=port, log=log_path)
    if rig.driver == "sim" and rig.log:
        from animotion.files import check_output

        check_output(rig.log)  # before the robot moves: a log that cannot be written is exit 2
    if rig.driver != "sim" and not rig.port:
        raise click.UsageError(f"the {rig.driver} driver needs a port: --port URL or `port` in the rig")
    return rig


def robot_view(plan):
    """The live view of `run` and `puppet` (animotion/terminal_view.py): bars and status on
    a terminal, with the timing stats on a line of their own; plain lines when piped."""
    from animotion.terminal_view import RobotView

    return RobotView(list(plan.dof_names), (plan.dof_kind == 1).tolist())


def measured(motor, dof_names) -> tuple[list[float | None] | None, dict[int, str] | None]:
    """Motor read-back for the view: per-DOF measured positions and fault marks, from
    `MotorProcess.health()` (matched by DOF name; None where a DOF is not read back)."""
    by_name = {d.name: d for d in motor.health().dofs}
    values: list[float | None] = []
    faults: dict[int, str] = {}
    for i, name in enumerate(dof_names):
        d = by_name.get(name)
        values.append(d.present if d is not None and math.isfinite(d.present) else None)
        if d is not None and d.faulted:
            faults[i] = f"fault (hw 0x{d.hw_error:02x})" if d.hw_error else "fault"
    return (values if any(v is not None for v in values) else None), (faults or None)


def live_loop(runtime, motor, rate: float, *, duration: float | None, until_done: bool,
              each_frame: Callable[[], bool] | None = None, each_second: Callable[[], None] | None = None,
              view=None, heap=None) -> bool:
    """Step the runtime in real time and feed the motor process until the duration,
    the end of the scene, `each_frame()` returning False, or Ctrl-C. Returns True
    when interrupted. The motor process is always stopped on the way out. `view`
    (`robot_view`): what the robot does, drawn as it goes. `heap` (a started
    `realtime.LiveHeap`): its collections run after a frame went out, and it is stopped
    on the way out."""
    from animotion.runtime.motor.clock import FixedRateClock

    clock = FixedRateClock(rate)
    wheels = bool((runtime.plan.dof_kind == 1).any())  # a robot without relative DOFs has none to stop
    say = view.say if view is not None else (lambda m: click.echo(m, err=True))
    next_report = 1.0
    interrupted = False
    if view is not None:
        view.__enter__()
    try:
        clock.start()
        while True:
            clock.wait()
            if each_frame is not None and not each_frame():
                break
            t0 = time.perf_counter()
            y = runtime.step()
            motor.send(y)
            if heap is not None:
                heap.idle(time.perf_counter() - t0)
            if view is not None and view.due(runtime.time):
                view.update(runtime.time, y, runtime.status(), *measured(motor, runtime.plan.dof_names))
            if duration is not None and runtime.time >= duration:
                break
            if until_done and runtime.done:
                break
            if runtime.time >= next_report:
                next_report += 1.0
                for msg in motor.events():
                    say(f"motor: {msg}")
                if each_second is not None:
                    each_second()
                if view is None:
                    click.echo(motor.stats().line())
                else:
                    view.line(motor.stats().line())
                if not motor.alive:
                    raise DriverError("the motor process ended unexpectedly")
    except KeyboardInterrupt:
        interrupted = True
        click.echo("interrupted: stopping" + (" the wheels" if wheels else ""), err=True)
    finally:
        motor.stop()
        if heap is not None:
            heap.stop()
        if view is not None:
            view.__exit__(None, None, None)  # the cursor back before the closing lines
        for msg in motor.events():
            click.echo(f"motor: {msg}", err=True)
    st, syn = motor.stats(), clock.stats()
    nonfinite = runtime.status().nonfinite
    click.echo(f"done: {st.frame} motor frames ({syn.frames} synthesized), lateness p50 {st.p50 * 1e3:.2f} ms"
               f" p99 {st.p99 * 1e3:.2f} ms max {st.max * 1e3:.2f} ms, overruns {st.overruns},"
               f" NaN replacements {st.nan}" + (f", {nonfinite} overflowed targets held at rest" if nonfinite else "")
               + _wheel_ending(st.wheels))
    return interrupted


def _wheel_ending(state: str) -> str:
    """What `done:` may say of the wheels: only what the motor process knows got out."""
    from animotion.runtime.motor.drivers.base import WHEELS_MOVING, WHEELS_STOPPED, WHEELS_UNSENT

    if state == WHEELS_MOVING:
        click.echo("motor: warning: the last command that got out to the wheels was not 0 (port lost, or the"
                   " device stopped reading); they may still be turning", err=True)
        return ", wheels NOT confirmed stopped"
    return {WHEELS_STOPPED: ", wheels stopped", WHEELS_UNSENT: ", no command reached the wheels"}.get(state, "")
