"""`animotion compile PATH -o PLAN [--dump]`"""
from __future__ import annotations

import click

from animotion.diagnostics import AnimotionError, format_text

from .common import front_end_process


@click.command("compile")
@click.argument("path")
@click.option("-o", "--output", "output", metavar="PLAN", help="Write the compiled plan to this file.")
@click.option("--dump", is_flag=True, help="Print the plan readably (Plan.dump()) to stdout.")
def command(path: str, output: str | None, dump: bool) -> None:
    """Compile an .act file to a plan file the runtime loads without the parser."""
    front_end_process()
    from animotion.compiler import build

    if output is None and not dump:
        raise click.UsageError("give -o PLAN (and/or --dump)")
    from animotion.cli.outputs import guard_output

    result = build(path)  # SourceError on errors: reported by run_guarded, exit 1
    if output is not None:
        guard_output(output, result.sources)
    warnings = [d for d in result.diagnostics if not d.is_error]
    if warnings:
        click.echo(format_text(warnings, result.sources), err=True, nl=False)
    if output is not None:
        try:
            result.plan.save(output)
        except OSError as e:
            raise AnimotionError(f"cannot write `{output}`: {e.strerror or e}") from None
    if dump:
        click.echo(result.plan.dump(), nl=False)
