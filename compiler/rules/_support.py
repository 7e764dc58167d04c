"""What the domain lint rules share: walking expressions, and evaluating them.

Rules that reason about motion (does a trigger shape jump? does a wheel drift?
how fast does a DOF move?) evaluate FUNCTION expressions numerically, straight
from the AST, with the runtime's own kernels (`runtime/ops.py`), noise tables
and trigger processes — so a lint verdict and a render never disagree about
what a function does. Inputs are held at their defaults; rules that cannot
judge an input-driven mapping statically skip it (`uses_inputs`).
"""
from __future__ import annotations

from typing import Iterator

import numpy as np

from animotion.dsl import ast
from animotion.runtime import noise as noise_mod
from animotion.runtime.ops import OP_INDEX, OPS, PERIODIC
from animotion.runtime.plan import BUILTIN_INPUTS
from animotion.runtime.bounds import is_seed
from animotion.runtime.trigger import TriggerEvents

from ..model import Model

# Local time a rule looks at: one full period of a noise table (the longest
# repeat any built-in has) sampled finely enough for the fastest sane tempo.
WINDOW = float(noise_mod.PERIOD)
STEP = 1.0 / 200.0


def children(e: ast.Expr) -> list[ast.Expr]:
    if isinstance(e, ast.Unary):
        return [e.operand]
    if isinstance(e, ast.Binary):
        return [e.left, e.right]
    if isinstance(e, ast.Call):
        return list(e.args)
    if isinstance(e, ast.Trigger):
        return [e.shape]
    return []


def walk(e: ast.Expr) -> Iterator[ast.Expr]:
    """Every node of `e`, pre-order, left to right."""
    stack = [e]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


def referenced_name(e: ast.Expr) -> ast.Name | None:
    """The function / noise name a node refers to (`NOISE1`, `BREATH(t / 2)`), if any."""
    if isinstance(e, ast.NameRef):
        return e.name
    if isinstance(e, ast.Call):
        return e.func
    return None


def names_used(e: ast.Expr, model: Model, _seen: frozenset[str] = frozenset()) -> Iterator[tuple[str, ast.Expr]]:
    """(name, the node in `e` that leads to it) for every function and noise table `e`
    uses, following user functions transitively (the node is always one of `e`'s own,
    so a diagnostic points into the expression the author is looking at)."""
    for node in walk(e):
        name = referenced_name(node)
        if name is None:
            continue
        text = name.text
        if text in model.noises:
            yield text, node
        elif text in model.functions and text not in _seen:
            yield text, node
            for inner, _ in names_used(model.functions[text].body, model, _seen | {text}):
                yield inner, node


def uses_inputs(e: ast.Expr, model: Model, _seen: frozenset[str] = frozenset()) -> bool:
    for node in walk(e):
        if isinstance(node, (ast.InputRef, ast.Follow)):
            return True
        name = referenced_name(node)
        if name is not None and name.text in model.functions and name.text not in _seen:
            if uses_inputs(model.functions[name.text].body, model, _seen | {name.text}):
                return True
    return False


def defined_in_main(model: Model, decl) -> bool:
    return decl.span.path == model.main_path


class Evaluator:
    """Evaluates expressions of one Model over arrays of local time (run seed 0)."""

    def __init__(self, model: Model):
        self.model = model
        self._tables: dict[str, np.ndarray] = {}
        self._triggers: dict[ast.Trigger, TriggerEvents] = {}
        self.inputs = {name: d for name, (d, _) in BUILTIN_INPUTS.items()}
        for name, decl in model.inputs.items():
            self.inputs[name] = decl.default.value if decl.default is not None else self.inputs.get(name, 0.0)

    def table(self, name: str) -> np.ndarray:
        if name not in self._tables:
            decl = self.model.noises[name]
            seed = int(decl.seed.value) if decl.seed is not None and is_seed(decl.seed.value) else list(self.model.noises).index(name) + 1
            self._tables[name] = noise_mod.gradients(0, seed)
        return self._tables[name]

    def __call__(self, e: ast.Expr, t: np.ndarray, _depth: int = 0) -> np.ndarray:
        if _depth > 64:  # a recursive function: the compiler reports it; lint gives up quietly
            raise RecursionError
        ev = lambda x: self(x, t, _depth + 1)  # noqa: E731
        if isinstance(e, ast.Number):
            return np.full(t.shape, float(e.value))
        if isinstance(e, ast.Time):
            return t
        if isinstance(e, ast.InputRef):
            return np.full(t.shape, float(self.inputs.get(e.name, 0.0)))
        if isinstance(e, ast.Follow):
            return np.full(t.shape, float(self.inputs.get(e.input.name, 0.0)))
        if isinstance(e, ast.Unary):
            return -ev(e.operand)
        if isinstance(e, ast.Binary):
            return OPS[OP_INDEX[e.op]].fn(ev(e.left), ev(e.right))
        if isinstance(e, ast.NameRef):
            return self._apply(e.name.text, [t], _depth)
        if isinstance(e, ast.Call):
            return self._apply(e.func.text, [ev(a) for a in e.args], _depth)
        if isinstance(e, ast.Trigger):
            return self._trigger(e, t, _depth)
        raise TypeError(type(e).__name__)

    def _apply(self, name: str, args: list[np.ndarray], depth: int) -> np.ndarray:
        if name in self.model.noises:
            return noise_mod.noise(self.table(name), args[0])
        if name in self.model.functions:
            return self(self.model.functions[name].body, args[0], depth + 1)
        spec = OPS[OP_INDEX[name]]
        return spec.fn(*args)

    def shape(self, trig: ast.Trigger, u: np.ndarray) -> np.ndarray:
        """A trigger's shape at phases u (its own `t` runs 0..1 over an event)."""
        return self(trig.shape, u)

    def _trigger(self, trig: ast.Trigger, t: np.ndarray, depth: int) -> np.ndarray:
        events = self._triggers.get(trig)
        if events is None:
            opts = {o.key: float(o.value.value) for o in trig.options}
            seed = opts.get("seed", 1.0)
            try:  # options outside their bounds are errors already: evaluate the shape held at its start
                events = TriggerEvents(opts.get("rate", 1.0), opts.get("gap", 0.0), opts.get("length", 1.0), 0,
                                       int(seed) if is_seed(seed) else 1)
            except ValueError:
                events = None
            self._triggers[trig] = events
        return self(trig.shape, events.phase(t) if events is not None else np.zeros_like(t), depth + 1)


def trigger_options(trig: ast.Trigger) -> dict[str, float]:
    return {o.key: float(o.value.value) for o in trig.options}


def window() -> np.ndarray:
    return np.arange(0.0, WINDOW, STEP)


def is_known_callable(name: str, model: Model) -> bool:
    return name in model.noises or name in model.functions or name in OP_INDEX or name in PERIODIC
