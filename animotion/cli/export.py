"""`animotion export PLAN_OR_ACT --target c -o DIR`: the runtime as a C library for a microcontroller."""
from __future__ import annotations

import click

from animotion.cli.common import load_program
from animotion.diagnostics import AnimotionError


@click.command("export")
@click.argument("path")
@click.option("--target", type=click.Choice(["c"]), required=True, help="What to generate: c = a C99 library (anim.h, anim.c).")
@click.option("-o", "--output", "output", required=True, metavar="DIR", help="Directory to write into (made if missing).")
@click.option("--tempo/--no-tempo", default=True, show_default=True,
              help="Include anim_set_tempo() and tempo matching (28 bytes of RAM per action).")
def command(path: str, target: str, output: str, tempo: bool) -> None:
    """Generate PATH's plan as code for a board that runs without a computer (see docs/export-c.md)."""
    from animotion.codegen.c_export import export_c, stack_bytes, state_bytes  # lazily: only this command loads it

    plan, _sources = load_program(path)
    try:
        library = export_c(plan, tempo=tempo)
        written = library.write(output)
    except (ValueError, NotImplementedError) as e:
        raise AnimotionError(f"{path}: cannot export: {e}") from None
    except (FileExistsError, NotADirectoryError) as e:
        raise click.UsageError(f"-o {output}: {e}") from None
    except OSError as e:
        raise AnimotionError(f"cannot write into `{output}`: {e.strerror or e}") from None
    for w in library.warnings:
        click.echo(f"animotion: warning: {w}", err=True)
    click.echo(f"wrote {', '.join(str(p) for p in written)}: {plan.n_dofs} DOFs, {plan.n_behaviours} behaviours; "
               f"{state_bytes(plan, tempo=tempo)} bytes of RAM for the state, about {stack_bytes(plan)} of stack per step")
