"""The `animotion` command. Each subcommand lives in its own module, imported
only when it runs (so `animotion lint` never loads pyserial, and a robot that
only runs plans never needs lark)."""
from __future__ import annotations

import importlib
import importlib.util
import os
import sys
import time

STARTED = time.monotonic()  # the interpreter is up (a show robot's join trace measures from here)
HURRY_ENV = "ANIMOTION_JOIN_HURRY"  # "0": a joining robot starts at the niceness it was given

_hurried = None  # the undo of a joining robot's hurry (realtime.hurry), until its `run` takes it


def _hurry(joining: bool) -> None:
    global _hurried
    if joining and _hurried is None and os.environ.get(HURRY_ENV, "1") != "0":
        from animotion.runtime.realtime import defer_collection, hurry  # os and gc: nothing of numpy's

        nice, collect = hurry(), defer_collection()

        def undo() -> None:
            nice()
            collect()

        _hurried = undo


# `animotion run ROBOT --join SHOW` (re)joining mid-show hurries from here, before click, numpy and the
# rest load (the CPU-bound part of a rejoin), up to its first show frame: at a lower niceness where
# permitted, without the cyclic garbage collector's runs (realtime.defer_collection); `run_hurry`
# hands it over
_hurry(sys.argv[1:2] == ["run"] and any(a == "--join" or a.startswith("--join=") for a in sys.argv[2:]))

import click  # noqa: E402


def run_hurry(joining: bool):
    """For the `run` command: the undo of the start's hurry if this run joins a show (hurried now if
    the process's arguments did not say so, e.g. `main(argv)`), else None (a hurry taken is undone)."""
    global _hurried
    _hurry(joining)
    undo, _hurried = _hurried, None
    if undo is not None and not joining:
        undo()
        return None
    return undo

# command name -> module (each module defines `command`, a click.Command)
COMMANDS = {  # in the order a user meets them: try, write, check, look, drive, ship
    "demo": "demo",
    "lint": "lint",
    "fmt": "fmt",
    "list": "list_cmd",
    "render": "render",
    "plot": "plot",
    "preview": "preview",
    "run": "run",
    "puppet": "puppet",
    "show": "show",
    "compile": "compile_cmd",
    "export": "export",
    "test": "golden",
    "lsp": "lsp",
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return [name for name in COMMANDS if importlib.util.find_spec(f"{__name__}.{COMMANDS[name]}")]

    def get_command(self, ctx, name):
        module = COMMANDS.get(name)
        if module is None or importlib.util.find_spec(f"{__name__}.{module}") is None:
            return None
        return importlib.import_module(f"{__name__}.{module}").command

    def format_commands(self, ctx, formatter):
        # each summary in full (click cuts short_help at 45 characters)
        rows = [(name, cmd.get_short_help_str(limit=200)) for name in self.list_commands(ctx)
                if (cmd := self.get_command(ctx, name)) is not None and not cmd.hidden]
        if rows:
            with formatter.section("Commands"):
                formatter.write_dl(rows)


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="animotion")
def cli() -> None:
    """Lifelike robot motion from .act files (Snibbe, Scheeff & Rahardja, ICAR '99)."""


def main(argv: list[str] | None = None) -> None:
    """Entry point: usage errors exit 2, findings 1; never a traceback."""
    from animotion.cli.common import finish, one_blas_thread, run_guarded

    one_blas_thread()
    # the console command (argv from the command line) may end without the teardown; a caller
    # that passes argv (a test, a program running a command in-process) gets SystemExit
    finish(run_guarded(cli, argv), whole_process=argv is None)
