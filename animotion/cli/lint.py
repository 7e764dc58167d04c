"""`animotion lint PATH... [--format text|json] [--strict]`"""
from __future__ import annotations

import click

from animotion.diagnostics import format_json, format_text

from .common import EXIT_FINDINGS, exit_with, front_end_process


@click.command("lint")
@click.argument("paths", nargs=-1, required=True, metavar="PATH...")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="text: path:line:col: severity[CODE]: message, with the source line; json: a list of objects.")
@click.option("--strict", is_flag=True, help="Warnings fail the lint too.")
@click.option("--rig", "rig", metavar="RIG.toml", help="Also check against this rig: its file, and motion faster than its max_speed (W410).")
def command(paths: tuple[str, ...], fmt: str, strict: bool, rig: str | None) -> None:
    """Check .act files: syntax, names, values and lint rules. Exit 1 on errors (on warnings too with --strict)."""
    front_end_process()
    from animotion.compiler import lint_paths

    diags, sources = lint_paths(paths, rig)
    if fmt == "json":
        click.echo(format_json(diags), nl=False)
    elif diags:
        click.echo(format_text(diags, sources), nl=False)
    if any(d.is_error or strict for d in diags):
        exit_with(EXIT_FINDINGS)


__all__ = ["command"]
