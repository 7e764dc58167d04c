"""`animotion fmt [--check] PATH...`: the one canonical layout for .act files."""
from __future__ import annotations

import os

import click

from .common import EXIT_FINDINGS, exit_with


def _act_files(paths: tuple[str, ...]) -> list[str]:
    """The files given, and the .act files below each folder given (sorted)."""
    out: list[str] = []
    for p in paths:
        if os.path.isdir(p):
            for root, dirs, files in os.walk(p):
                dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d != "node_modules")
                out.extend(os.path.join(root, f) for f in sorted(files) if f.endswith(".act"))
        else:
            out.append(p)
    return out


@click.command("fmt")
@click.argument("paths", nargs=-1, required=True, metavar="PATH...")
@click.option("--check", is_flag=True, help="Change nothing: print a diff of what would change, exit 1 if anything would.")
def command(paths: tuple[str, ...], check: bool) -> None:
    """Format .act files (folders: every .act file below) in the canonical layout, in place.

    Comments are kept and the program is unchanged (the same Plan); a file with
    syntax errors is left as it is and its errors are printed. Exit 1 on errors,
    and with --check when a file is not formatted.
    """
    from animotion.compiler.imports import read_text
    from animotion.diagnostics import Span
    from animotion.diagnostics import format_text as format_diagnostics
    from animotion.dsl.formatter import FormatError, format_text
    from animotion.files import atomic_path

    failed = changed = False
    for path in _act_files(paths):
        text, diags = read_text(path, Span.point(path), "E200", "file")
        if text is None:
            click.echo(format_diagnostics(diags), err=True, nl=False)
            failed = True
            continue
        try:
            formatted = format_text(text, path)
        except FormatError as e:
            click.echo(format_diagnostics(e.diagnostics, {path: text}), err=True, nl=False)
            failed = True
            continue
        if formatted == text:
            continue
        changed = True
        if check:
            import difflib

            diff = difflib.unified_diff(text.splitlines(True), formatted.splitlines(True), f"{path} (now)", f"{path} (formatted)")
            click.echo("".join(diff), nl=False)
            continue
        with atomic_path(path) as tmp:
            with open(tmp, "w", encoding="utf-8", newline="\n") as f:
                f.write(formatted)
            os.chmod(tmp, os.stat(path).st_mode & 0o7777)
        click.echo(f"formatted {path}", err=True)
    if failed or (check and changed):
        exit_with(EXIT_FINDINGS)


__all__ = ["command"]
