"""What the domain lint rules share: walking expressions, and running them.

Rules that reason about motion (does a trigger shape jump? does a wheel drift?
how fast does a DOF move?) need a function's values. They never evaluate the
AST themselves: `lowered(model)` lowers the model's mappings and trigger shapes
with the compiler's own `ExprCompiler` (trigger seeds, noise seeds, inputs and
constant folding exactly as the compile does) and runs the programs with
`runtime.programs.Programs` -- the code the robot runs -- at run seed 0 (the
default of `render` and `run`) with every input at its default. So what lint
believes a mapping does is what a render plays. Rules that cannot judge an
input-driven mapping statically skip it (`reads_inputs`).
"""
from __future__ import annotations

import numpy as np

from animotion.diagnostics import DiagnosticBag
from animotion.dsl import ast
from animotion.runtime import noise as noise_mod
from animotion.runtime.plan import Plan

from ..expressions import ExprCompiler, children, model_triggers, walk  # noqa: F401 (children, walk: for the rules)
from ..lower import expression_plan
from ..model import Model
from ..reach import Meter

# Local time a rule looks at: one full period of a noise table (the longest
# repeat any built-in has) sampled finely enough for the fastest sane tempo.
WINDOW = float(noise_mod.PERIOD)
STEP = 1.0 / 200.0


def referenced_name(e: ast.Expr) -> ast.Name | None:
    """The function / noise name a node refers to (`NOISE1`, `BREATH(t / 2)`), if any."""
    if isinstance(e, ast.NameRef):
        return e.name
    if isinstance(e, ast.Call):
        return e.func
    return None


class Lowered:
    """One Model's action mappings (the main file's) and trigger shapes as lowered programs,
    run by the runtime's `Programs` (through `reach.Meter`, which W411 measures with too).

    From the compile's own Plan when the program has no errors; else (or for a bare
    model) lowered here with a fresh ExprCompiler whose diagnostics are dropped -- the
    compile reports them -- so a mapping or trigger that does not lower has no programs."""

    def __init__(self, model: Model, plan: Plan | None = None):
        self._maps: dict[int, tuple[int, int, int]] = {}  # id(ast.DofMap) -> LOW, HIGH, FUNCTION programs
        if plan is None:
            plan = self._lower(model)
        else:
            action_index = {n: i for i, n in enumerate(plan.action_names)}
            dof_index = {n: i for i, n in enumerate(plan.dof_names)}
            for action, m in _main_maps(model):
                a, d = action_index.get(action.name.text), dof_index.get(m.dof.text)
                if a is not None and d is not None and plan.action_mask[a, d]:
                    self._maps[id(m)] = (int(plan.action_low[a, d]), int(plan.action_high[a, d]), int(plan.action_func[a, d]))
        self.plan = plan
        # trigger sites are numbered in source order over every declaration (as the compiler numbers them)
        self._sites = {trig.span: i for i, trig in enumerate(model_triggers(model))}
        self.meter = Meter(plan)
        self.programs = self.meter.programs
        self._defaults = np.asarray(plan.input_default, dtype=np.float64)

    def _lower(self, model: Model) -> Plan:
        exprs = ExprCompiler(model, DiagnosticBag())
        roots: list[tuple[object, str]] = []
        at: dict[int, int] = {}
        for _, m in _main_maps(model):
            nodes = [exprs.lower(x) for x in (m.low, m.high, m.func)]
            if all(n is not None for n in nodes):
                at[id(m)] = len(roots)
                roots.extend((n, "") for n in nodes)
        for trig in model_triggers(model):
            exprs.lower(trig)  # every written trigger (one no mapping uses too): its shape program
        plan, index = expression_plan(model, exprs, roots)
        self._maps = {k: (index[r], index[r + 1], index[r + 2]) for k, r in at.items()}
        return plan

    def mapping(self, m: ast.DofMap) -> tuple[int, int, int] | None:
        """The LOW, HIGH and FUNCTION programs of mapping `m`; None if it does not lower."""
        return self._maps.get(id(m))

    def shape(self, trig: ast.Trigger) -> int | None:
        """The program of a written trigger's shape (its own `t` runs 0..1 over an event); None if it does not lower."""
        i = self._sites.get(trig.span)
        p = -1 if i is None or i >= len(self.plan.trig_shape) else int(self.plan.trig_shape[i])
        return p if p >= 0 else None

    def length(self, trig: ast.Trigger) -> float:
        """A written trigger's event length in seconds (call only when `shape` is not None)."""
        return float(self.plan.trig_length[self._sites[trig.span]])

    def run(self, p: int, t: np.ndarray) -> np.ndarray:
        """Program p at local times t, every input at its default."""
        inputs = np.broadcast_to(self._defaults, (len(t), len(self._defaults)))
        return np.broadcast_to(self.programs.run(p, t, inputs), t.shape)

    def values(self, m: ast.DofMap, t: np.ndarray) -> np.ndarray | None:
        """LOW + (HIGH - LOW) * FUNCTION of mapping `m` at local times t (inputs at their defaults)."""
        progs = self.mapping(m)
        if progs is None:
            return None
        lo, hi, fn = (self.run(p, t) for p in progs)
        return lo + (hi - lo) * fn

    def reads_inputs(self, m: ast.DofMap) -> bool:
        """Whether mapping `m` reads an input (through a trigger's shape too)."""
        progs = self.mapping(m)
        return progs is not None and any(self.meter.channels(p) for p in progs)


def _main_maps(model: Model):
    for action in model.actions.values():
        if model.defined_in_main(action):  # rules judge the main file only
            for m in action.maps:
                yield action, m


_CACHE: list[tuple[Model, object, Lowered]] = []


def lowered(model: Model, ctx=None) -> Lowered:
    """The model's Lowered (from `ctx.plan` when the compile made one), built once however
    many rules ask; the last few kept."""
    plan = getattr(ctx, "plan", None)
    for mod, pl, low in _CACHE:
        if mod is model and pl is plan:
            return low
    low = Lowered(model, plan)
    _CACHE.insert(0, (model, plan, low))
    del _CACHE[4:]
    return low


def window() -> np.ndarray:
    return np.arange(0.0, WINDOW, STEP)
