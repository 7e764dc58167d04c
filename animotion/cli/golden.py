"""`animotion test [PATH...] [--update]`: run golden cases (see `animotion.golden`)."""
from __future__ import annotations

import os

import click

from .common import EXIT_FINDINGS, EXIT_OK, EXIT_USAGE, exit_with

DEFAULT_ROOT = os.path.join("tests", "golden")


@click.command("test")
@click.argument("paths", nargs=-1, metavar="[PATH...]")
@click.option("--update", is_flag=True, help="Rewrite the expected outputs from what the cases produce now (then review them!).")
@click.option("-q", "--quiet", is_flag=True, help="Print only failures and the summary.")
def command(paths: tuple[str, ...], update: bool, quiet: bool) -> None:
    """Run golden cases: render traces, lint output and plan dumps against their expected files.

    PATH is a case file or a folder searched for render/, lint/ and plan/ cases
    (default: tests/golden). Exit 1 when any case differs, 2 when --update
    cannot write an expected file (a link, not a regular file, a read-only folder).
    """
    from animotion.diagnostics import OutputError
    from animotion.golden import CaseError, discover, run_case

    roots = list(paths) or [str(DEFAULT_ROOT)]
    try:
        cases = discover(roots)
    except CaseError as e:
        click.echo(f"animotion test: {e}", err=True)
        exit_with(EXIT_USAGE)
    if not cases:
        click.echo(f"animotion test: no golden cases under {', '.join(roots)}"
                   " (cases live in render/, lint/ or plan/ folders)", err=True)
        exit_with(EXIT_USAGE)
    failed = updated = unwritable = 0
    for case in cases:
        try:
            outcome = run_case(case, update=update)
        except CaseError as e:
            click.echo(f"ERROR {case.name}: {e}")
            failed += 1
            continue
        except OutputError as e:  # this expected file stays as it was; the other cases still run
            click.echo(f"ERROR {case.name}: {e}")
            failed += 1
            unwritable += 1
            continue
        if outcome.updated:
            updated += 1
            click.echo(f"updated {case.name} -> {case.expected}")
        elif outcome.ok:
            if not quiet:
                click.echo(f"ok      {case.name}")
        else:
            failed += 1
            click.echo(f"FAIL    {case.name}  ({case.path})")
            click.echo(outcome.report)
    summary = f"{len(cases) - failed} passed, {failed} failed"
    if update:
        summary += f", {updated} updated" + (" — read every updated file before you commit it" if updated else "")
    click.echo(summary)
    exit_with(EXIT_USAGE if unwritable else EXIT_FINDINGS if failed else EXIT_OK)
