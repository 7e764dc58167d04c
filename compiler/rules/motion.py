"""Rules that evaluate motion: W406 trigger-jump, W407 relative-drift, W410 too-fast-for-rig.

Each runs the lowered programs with the runtime's own evaluator (see
`_support.Lowered`), so they judge what the robot will actually do, not how the
text looks.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from animotion.diagnostics import SourceError, warning
from animotion.dsl import ast

from ..expressions import model_triggers
from ..lint import rule
from ._support import STEP, Lowered, lowered, window

JUMP = 1e-3  # shape(1) - shape(0) beyond this is a visible jump
DRIFT = 0.01  # mean wheel velocity (fraction of top speed) that counts as drifting


def _triggers(model):
    """Every trigger written in the main file, each once (a node's span is in its declaration's file)."""
    return [trig for trig in model_triggers(model) if trig.span.path == model.main_path]


@rule("W406", "trigger-jump", "a trigger shape that does not end where it starts")
def trigger_jump(model, ctx):
    low = lowered(model, ctx)
    for trig in _triggers(model):
        p = low.shape(trig)
        if p is None:  # it does not compile: the compiler reports why
            continue
        s0, s1 = low.run(p, np.array([0.0, 1.0]))
        if abs(s1 - s0) > JUMP:
            yield warning(
                "W406",
                f"this trigger's shape starts at {s0:.3g} and ends at {s1:.3g}: between events the trigger holds"
                f" the start value, so every event ends with a jump from {s1:.3g} back to {s0:.3g};"
                " use a shape that returns to its start (rcos, 1 - rcos(t), a hump)",
                trig.shape.span,
            )


@rule("W407", "relative-drift", "a relative-DOF (wheel) mapping whose mean velocity is not 0")
def relative_drift(model, ctx):
    low = lowered(model, ctx)
    t = None
    for action in model.actions.values():
        if not model.defined_in_main(action):
            continue
        for m in action.maps:
            dof = model.dofs.get(m.dof.text)
            if dof is None or dof.kind != "relative" or low.mapping(m) is None or low.reads_inputs(m):
                continue
            t = window() if t is None else t
            mean = float(np.mean(low.values(m, t)))
            if abs(mean) > DRIFT:
                way = "forward" if mean > 0 else "backward"
                yield warning(
                    "W407",
                    f"{m.dof.text} is relative (a velocity), and this mapping averages {mean:+.3g}: the robot creeps"
                    f" {way} at {abs(mean):.0%} of top speed for as long as `{action.name.text}` plays;"
                    " centre it on 0 (e.g. LOW = -HIGH with a symmetric function) or drive it from an input",
                    m.span,
                )


# ---------------------------------------------------------------- W410


def rig_speeds(rig, plan) -> dict[str, float]:
    """DOF name -> max_speed (normalized units per second), as the motor layer will apply it:
    the rig read by the runtime's own reader (`runtime/motor/rig.py`, defaults included)
    against the program's DOFs. `rig` is a rig file's path or a loaded `Rig`. Nothing when
    the program has errors (no plan) or the rig file has: `lint --rig` reports the broken
    rig file itself, with its positions."""
    if rig is None:
        return {}
    if isinstance(rig, (str, Path)):
        if plan is None:
            return {}
        from animotion.runtime.motor.rig import load_rig  # only with --rig: plain lint loads no motor code

        try:
            rig = load_rig(rig, plan)
        except SourceError:
            return {}
    return {d.name: float(d.max_speed) for d in rig.dofs}


def _max_slope(low: Lowered, model, m: ast.DofMap, func: int, t: np.ndarray) -> float:
    """max |f'(t)| per second of local time: a trigger's shape over one event, else a dense grid."""
    target = m.func
    if isinstance(target, ast.NameRef) and target.name.text in model.functions:
        target = model.functions[target.name.text].body
    shape = low.shape(target) if isinstance(target, ast.Trigger) else None
    if shape is not None:
        u = np.linspace(0.0, 1.0, 4001)
        s = low.run(shape, u)
        return float(np.max(np.abs(np.gradient(s, u)))) / low.length(target)
    f = low.run(func, t)
    return float(np.max(np.abs(np.gradient(f, STEP)))) if len(f) > 1 else 0.0


@rule("W410", "too-fast-for-rig", "with --rig: a mapping faster than the DOF's max_speed")
def too_fast_for_rig(model, ctx):
    speeds = rig_speeds(ctx.rig, ctx.plan)
    if not speeds:
        return
    low = lowered(model, ctx)
    t = window()
    for action in model.actions.values():
        if not model.defined_in_main(action):
            continue
        tempo = action.tempo.value if action.tempo is not None else 1.0
        for m in action.maps:
            dof = model.dofs.get(m.dof.text)
            limit = speeds.get(m.dof.text)
            progs = low.mapping(m)
            if dof is None or dof.kind != "absolute" or limit is None or progs is None:
                continue
            amplitude = float(np.max(np.abs(low.run(progs[1], t) - low.run(progs[0], t))))
            slope = _max_slope(low, model, m, progs[2], t)
            speed = amplitude * slope * tempo
            if speed > limit * (1 + 1e-6):
                yield warning(
                    "W410",
                    f"{m.dof.text} moves at up to {speed:.3g} /s here (|HIGH - LOW| {amplitude:.3g} x max|f'|"
                    f" {slope:.3g} /s x tempo {tempo:g}), faster than the rig's max_speed {limit:g} /s:"
                    " the motor layer will slew-limit it, so the motion lags and flattens; slow the function,"
                    " lower the tempo or narrow LOW..HIGH",
                    m.span,
                )
