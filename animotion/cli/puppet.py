"""`animotion puppet PATH [--input keyboard|gamepad[:DEV]|serial:URL] [--driver ...]`

The paper's puppet control: an operator steers gaze, mobility, facial emotions
and body moods live (docs/puppet.md); the robot performs them in its mood. On a
terminal the screen shows what the robot does and which key does what; the key
map in `--help` comes from the same tables (runtime/input_devices.py).
"""
from __future__ import annotations

import sys

import click

from animotion.cli.common import exit_with, load_program
from animotion.cli.live import check_rate, live_loop, motor_options, resolve_rig, robot_view
from animotion.cli.options import behaviour_option, filter_option, path_argument, rate_option, seed_option


def open_controller(spec: str, pages: int = 1):
    from animotion.runtime import input_devices as dev

    if spec == "keyboard":
        if not sys.stdin.isatty():
            raise click.UsageError("--input keyboard needs a terminal; use --input serial:URL or gamepad")
        return dev.KeyboardController(pages=pages)
    if spec == "gamepad" or spec.startswith("gamepad:"):
        path = spec.partition(":")[2] or "/dev/input/js0"
        try:
            return dev.JoystickController(path)
        except OSError as e:
            raise click.UsageError(f"cannot open game pad {path}: {e.strerror}") from None
    if spec.startswith("serial:"):
        import serial

        try:
            return dev.SerialController(spec[len("serial:") :])
        except (serial.SerialException, ValueError) as e:
            raise click.UsageError(f"cannot open controller port {spec[len('serial:'):]}: {e}") from None
    raise click.UsageError(f"--input must be keyboard, gamepad[:DEVICE] or serial:URL, not {spec!r}")


def key_map(spec: str, mapping, puppeteer, controller) -> list[str]:
    """What each control of this controller does, with the behaviours' names."""
    from animotion.runtime import input_devices as dev

    if spec == "keyboard":
        return dev.keyboard_help(mapping, controller.decoder.page)
    if spec.startswith("gamepad"):
        return dev.gamepad_help(mapping, puppeteer.bank_name)
    return ["buttons: " + " · ".join(mapping.legend())]


class PuppetCommand(click.Command):
    """`--help` ends with the key map, generated from the controllers' own tables."""

    def format_epilog(self, ctx, formatter) -> None:
        from animotion.runtime import input_devices as dev

        for title, lines in (("Keyboard", dev.keyboard_help()), ("Game pad", dev.gamepad_help())):
            with formatter.section(title):
                for line in lines:
                    formatter.write_text(line)
        super().format_epilog(ctx, formatter)


@click.command("puppet", cls=PuppetCommand)
@path_argument
@click.option("--input", "input_spec", default="keyboard", show_default=True, metavar="SPEC",
              help="keyboard | gamepad[:/dev/input/jsN] | serial:URL")
@behaviour_option("Start in this behaviour (default: the robot's idle behaviour).")
@click.option("--faces", default="face", show_default=True, metavar="GROUP", help="Group the face buttons choose from.")
@click.option("--moods", default="body", show_default=True, metavar="GROUP", help="Group the mood buttons choose from.")
@motor_options
@rate_option
@click.option("--duration", type=float, metavar="SEC", help="Stop after this many seconds (default: quit or Ctrl-C).")
@seed_option
@filter_option
@click.option("--record", "record_path", metavar="TAKE.act",
              help="Record the performance as a scene in .act text (docs/puppet.md, \"Recording a take\").")
def command(path, input_spec, behaviour, faces, moods, driver, port, rig_path, watchdog, log_path, rate, duration,
            seed, filter_name, record_path) -> None:
    """Puppeteer PATH's robot live, as the paper's operator did with a game pad."""
    from animotion.runtime import commands as C
    from animotion.runtime.engine import Runtime
    from animotion.runtime.input_devices import keyboard_pages
    from animotion.runtime.motor.process import MotorProcess
    from animotion.runtime.puppet import Kill, Puppeteer, PuppetMap, Quit
    from animotion.runtime.realtime import LiveHeap, keep_heap

    check_rate(rate, duration, watchdog)
    plan, _ = load_program(path)
    rig = resolve_rig(plan, rig_path, driver, port, log_path)
    keep_heap()  # freed memory is reused, not faulted in again inside a live frame
    runtime = Runtime(plan, rate=rate, seed=seed, behaviour=behaviour, filter=filter_name, idle=True)
    recorder = None
    if record_path is not None:
        from animotion.cli.recording import start_recording

        recorder = start_recording(record_path, path, plan, runtime, seed)
    runtime.prime()  # the filter's look-ahead is filled before the motor's watchdog starts counting
    mapping = PuppetMap(plan, faces=faces, moods=moods)
    puppeteer = Puppeteer(mapping)
    controller = open_controller(input_spec, keyboard_pages(mapping))
    heap = LiveHeap(1.0 / rate).start()  # no garbage collection inside a live frame (realtime.py)
    motor = MotorProcess(rig, rate, watchdog=watchdog)
    view = robot_view(plan)
    try:
        motor.start()
        click.echo(f"puppeteering {plan.robot} on {rig.driver} with {input_spec} at {rate:g} Hz")
        if not view.tty:  # on a terminal the key map is part of the live view
            click.echo("  " + "  ".join(mapping.legend()))
            for line in key_map(input_spec, mapping, puppeteer, controller):
                click.echo(line)
        killed = [False]
        shown = [None]  # the (page, bank) the key map on screen was made for

        def each_frame() -> bool:
            if recorder is not None:
                recorder.tick(runtime.time, runtime.frame)
            for cmd in puppeteer.update(controller.poll()):
                if isinstance(cmd, Quit):
                    return False
                if isinstance(cmd, Kill):
                    motor.command("kill")
                    killed[0] = True
                    view.say("KILLED: wheels stopped, torque off (reset resumes)")
                    continue
                if isinstance(cmd, C.Reset) and killed[0]:
                    motor.command("resume")
                    killed[0] = False
                runtime.command(cmd)
            where = (getattr(getattr(controller, "decoder", None), "page", 0), puppeteer.bank)
            if where != shown[0]:  # a new page or bank: the keys now choose other behaviours
                shown[0], view.keymap = where, key_map(input_spec, mapping, puppeteer, controller)
            return True

        def report_refused() -> None:
            refused = controller.take_report()
            if refused:
                view.say(refused)

        def each_second() -> None:
            report_refused()

        interrupted = live_loop(runtime, motor, rate, duration=duration, until_done=False,
                                each_frame=each_frame, each_second=each_second, view=view, heap=heap)
        refused = controller.take_report()
        if refused:  # the view has closed: a plain line
            click.echo(refused, err=True)
    finally:
        controller.close()
        if recorder is not None:  # however the session ended: nothing recorded is lost
            recorder.save(runtime.frame)
            click.echo(f"recorded {runtime.frame / rate:.1f} s to {record_path}")
    if interrupted:
        exit_with(130)
