"""W402 unused-function, W403 unused-noise: definitions nothing reaches.

A function or noise table that no action uses (directly, or through the
functions an action uses) never moves the robot. Usually it is a typo'd or
renamed reference, or something left over from an experiment.
"""
from __future__ import annotations

from typing import Iterator

from animotion.diagnostics import warning

from ..lint import rule
from ._support import referenced_name, walk


def _direct(e) -> Iterator[str]:
    for node in walk(e):
        name = referenced_name(node)
        if name is not None:
            yield name.text


def _reached(model) -> set[str]:
    """Every function and noise table some action's LOW, HIGH or FUNCTION reaches (each
    function's body is walked once, however many actions use it: the editor re-lints often)."""
    todo = [n for action in model.actions.values() for m in action.maps for e in (m.low, m.high, m.func) for n in _direct(e)]
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if name in model.functions:
            todo.extend(_direct(model.functions[name].body))
    return {n for n in seen if n in model.functions or n in model.noises}


def _unused(model, decls, code: str, what: str):
    reached = model.derived("reached", _reached)  # W402 and W403 both ask
    for name, decl in decls.items():
        if name not in reached and model.defined_in_main(decl):
            yield warning(code, f"{what} `{name}` is not used by any action", decl.name.span)


@rule("W402", "unused-function", "a function no action uses")
def unused_function(model, ctx):
    return _unused(model, model.functions, "W402", "function")


@rule("W403", "unused-noise", "a noise table no action uses")
def unused_noise(model, ctx):
    return _unused(model, model.noises, "W403", "noise table")
