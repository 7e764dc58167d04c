"""Options several commands share, defined once so they mean the same everywhere:
PATH, --behaviour/--scene, --rate (30 Hz, the paper's), --seed, --filter, --duration."""
from __future__ import annotations

import functools

import click

RATE = 30.0  # frames per second when none is given: the paper's motor frame rate


def positive(ctx, param, value):
    if value is not None and not value > 0:
        raise click.BadParameter(f"must be positive, not {value}")
    return value


def path_argument(f):
    """PATH: an .act file, a library name (`pet.act`) or a compiled .plan."""
    return click.argument("path", metavar="PATH")(f)


def rate_option(f):
    return click.option("--rate", type=float, default=RATE, show_default=True, callback=positive, metavar="HZ",
                        help="Frames per second.")(f)


def seed_option(f):
    return click.option("--seed", type=int, default=0, show_default=True, metavar="N",
                        help="Seed of every random source (noise tables, random triggers).")(f)


def filter_option(f):
    return click.option("--filter", "filter_name", metavar="NAME", help="Global motion filter (a `filter` of PATH).")(f)


def deprecated_alias(old: str, dest: str, new: str, **kwargs):
    """A hidden old spelling of `new` that still works and says the new form on stderr."""

    def use(ctx, param, value):
        if value is not None:
            click.echo(f"animotion: warning: {old} is deprecated; use {new}", err=True)
            ctx.params[dest] = value
        return value

    def decorator(f):
        @click.option(old, f"_old_{dest}", hidden=True, expose_value=False, is_eager=False, callback=use, **kwargs)
        @functools.wraps(f)
        def wrapper(*args, **kw):
            return f(*args, **kw)

        return wrapper

    return decorator


def behaviour_option(help: str):
    return click.option("--behaviour", "--behavior", "behaviour", metavar="NAME", help=help)


def scene_option(help: str = "Play this scene."):
    return click.option("--scene", metavar="NAME", help=help)


def motion_source_options(f):
    """--behaviour NAME | --scene NAME: give at most one here; `require_source` then
    asks for exactly one once the program (and so its names) is loaded."""

    @behaviour_option("Play this behaviour.")
    @scene_option()
    @functools.wraps(f)
    def wrapper(*args, behaviour=None, scene=None, **kwargs):
        at_most_one_source(behaviour, scene)
        return f(*args, behaviour=behaviour, scene=scene, **kwargs)

    return wrapper


def at_most_one_source(behaviour: str | None, scene: str | None) -> None:
    if behaviour is not None and scene is not None:
        raise click.UsageError("give at most one of --behaviour NAME or --scene NAME")


def require_source(plan, behaviour: str | None, scene: str | None, *, what: str = "give exactly one of") -> None:
    """Usage error naming what PATH offers when neither --behaviour nor --scene is given."""
    if behaviour is None and scene is None:
        from animotion.cli.inventory import choices

        raise click.UsageError(f"{what} --behaviour NAME or --scene NAME; {choices(plan)}")
