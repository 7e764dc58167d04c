"""`animotion list PATH`: the robot's DOFs, actions, behaviours, scenes, inputs, filters."""
from __future__ import annotations

import click

from animotion.cli.common import load_program
from animotion.cli.options import path_argument


@click.command("list")
@path_argument
def command(path: str) -> None:
    """List PATH's DOFs, actions, behaviours, scenes, inputs and filters (a .plan too)."""
    from animotion.cli.inventory import describe

    plan, _ = load_program(path)
    for line in describe(plan):
        click.echo(line)
