"""W412 level-above-one: a scene selects a behaviour at a level above 1.

A level scales the behaviour's activation, and the compositor's convex sum
(Σ w·a·v / Σ w·a) only compares activations: `HAPPY 2` moves nothing further
than `HAPPY 1` (every position stays between its LOW and HIGH), it makes
HAPPY's actions count double against every other behaviour on the DOFs they
share. That is rarely what "more happy" was meant to mean, so say so.
"""
from __future__ import annotations

from animotion.diagnostics import warning

from ..lint import rule


@rule("W412", "level-above-one", "a scene level above 1")
def level_above_one(model, ctx):
    for scene in model.scenes.values():
        if not model.defined_in_main(scene):
            continue
        for ev in scene.events:
            if ev.kind != "select" or not ev.args or ev.args[0].value <= 1.0:
                continue
            level = ev.args[0].value
            yield warning(
                "W412",
                f"level {level:g} does not move `{ev.target.text}` further (positions stay between LOW and HIGH):"
                f" it weighs its actions x{level:g} against other behaviours on shared DOFs;"
                " for that, raise its weights instead (the behaviour then says so itself);"
                " for a stronger pose, widen LOW..HIGH",
                ev.args[0].span,
            )
