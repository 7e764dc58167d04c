"""The `animotion` command. Each subcommand lives in its own module, imported
only when it runs (so `animotion lint` never loads pyserial, and a robot that
only runs plans never needs lark)."""
from __future__ import annotations

import importlib
import importlib.util
import sys

import click

# command name -> module (each module defines `command`, a click.Command)
COMMANDS = {
    "lint": "lint",
    "fmt": "fmt",
    "lsp": "lsp",
    "compile": "compile_cmd",
    "render": "render",
    "run": "run",
    "test": "golden",
    "plot": "plot",
    "puppet": "puppet",
    "preview": "preview",
    "demo": "demo",
    "export": "export",
    "show": "show",
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        return [name for name in COMMANDS if importlib.util.find_spec(f"{__name__}.{COMMANDS[name]}")]

    def get_command(self, ctx, name):
        module = COMMANDS.get(name)
        if module is None or importlib.util.find_spec(f"{__name__}.{module}") is None:
            return None
        return importlib.import_module(f"{__name__}.{module}").command


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="animotion")
def cli() -> None:
    """Lifelike robot motion from .act files (Snibbe, Scheeff & Rahardja, ICAR '99)."""


def main(argv: list[str] | None = None) -> None:
    """Entry point: usage errors exit 2, findings 1; never a traceback."""
    from animotion.cli.common import run_guarded

    sys.exit(run_guarded(cli, argv))
