"""The `animotion` command. Each subcommand lives in its own module, imported
only when it runs (so `animotion lint` never loads pyserial, and a robot that
only runs plans never needs lark)."""
from __future__ import annotations

import importlib
import importlib.util
import time

STARTED = time.monotonic()  # the interpreter is up (a show robot's join trace measures from here)

import click  # noqa: E402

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
