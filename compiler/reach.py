"""Where motion can actually go: a Plan's programs measured by the runtime's own evaluator.

Lint (W411) and the editor's hover both want the *reachable* range of a
mapping or function — not its LOW and HIGH as written, but the values the
robot will be sent. They get it by running the lowered programs with
`runtime.programs.Programs`, the code the robot runs, over a noise table's
full period of local time and with every input it reads swept over its
domain (each combination of the domain's ends: the programs are monotone in
their inputs in practice, so the extremes lie there).
"""
from __future__ import annotations

import itertools
import math
from typing import Iterable

import numpy as np

from animotion.records import Frozen, _set
from animotion.runtime.commands import BUILTIN_RANGES
from animotion.runtime.noise import PERIOD
from animotion.runtime.ops import OPS
from animotion.runtime.plan import Plan
from animotion.runtime.programs import Batch, Programs

# What values an input takes: the puppeteer's sticks as the puppet layer sends
# them; a declared input is taken to be a level in [0, 1] (plus its default).
BUILTIN_DOMAIN = BUILTIN_RANGES  # the values look / drive give the built-in inputs
DECLARED_DOMAIN = (0.0, 1.0)
STEP = 1.0 / 32.0  # seconds of local time between samples: 8192 over the table's period
MAX_CORNERS = 64  # at most 6 inputs swept jointly; beyond, a sample of the corners

_KIND = [op.kind for op in OPS]
_INPUT_KIND = {i for i, op in enumerate(OPS) if op.kind == "input"}
_TRIGGER = next(i for i, op in enumerate(OPS) if op.name == "trigger")
_NAME = [op.name for op in OPS]
# Ops whose result lies in [0, 1] whatever their argument (in floating point too: `noise`'s
# docstring, sin and cos in [-1, 1] halved and shifted, u in [0, 1] squared and scaled)
_UNIT = {"noise", "rsin", "rcos", "smoothstep", "ease_in", "ease_out", "frac"}
TIME = (0.0, float(PERIOD))  # the local times `measure` samples lie in this
ROUNDING = 1e-15  # relative widening of a bound per rounded operation (a rounding is <= 2**-53)
UNIT = (-1e-12, 1.0 + 1e-12)  # the [0, 1] of those ops, with room for their few roundings


class Reach(Frozen):
    """The lowest and highest value measured, and the input values that give them."""

    __slots__ = ("low", "high", "at_low", "at_high")
    low: float
    high: float
    at_low: dict[str, float]
    at_high: dict[str, float]

    def __init__(self, low: float, high: float, at_low: dict[str, float], at_high: dict[str, float]):
        _set(self, "low", low)
        _set(self, "high", high)
        _set(self, "at_low", at_low)
        _set(self, "at_high", at_high)


def source_channel(plan: Plan, channel: int) -> int:
    """The input a follow() channel follows (itself for a plain input)."""
    while plan.input_source[channel] >= 0:
        channel = int(plan.input_source[channel])
    return channel


def input_domain(plan: Plan, channel: int) -> tuple[float, float]:
    """The values input `channel` can take (a follow() channel: those of the input it follows)."""
    channel = source_channel(plan, channel)
    name = plan.input_names[channel]
    lo, hi = BUILTIN_DOMAIN.get(name, DECLARED_DOMAIN)
    default = float(plan.input_default[channel])
    return min(lo, default), max(hi, default)


def local_time() -> np.ndarray:
    return np.arange(0.0, float(PERIOD), STEP)


class Meter:
    """Measures programs of one Plan (run seed 0); build once, measure many."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.programs = Programs(plan)
        self.tau = local_time()
        self._measured: dict[tuple, Reach] = {}
        self._values: dict[tuple, np.ndarray] = {}  # `prefetch`'s values of input-free programs a `measure` reads
        self._table: tuple[list, ...] | None = None
        self._keys: dict[int, tuple] = {}
        self._bounds: dict[int, tuple[float, float] | None] = {}
        self._timeless: dict[int, bool] = {}
        self._channels: dict[int, list[int]] = {}

    def channels(self, p: int) -> list[int]:
        """Input channels program p reads, through its trigger shapes too (once per program)."""
        found = self._channels.get(p)
        if found is None:
            found = self._channels[p] = self._read_channels(p)
        return found

    def _read_channels(self, p: int) -> list[int]:
        found: list[int] = []
        stack, seen = [p], set()
        while stack:
            q = stack.pop()
            if q < 0 or q in seen:
                continue
            seen.add(q)
            for op, _dst, a, _b, _c in self.programs.code[q]:
                if op in _INPUT_KIND and a not in found:
                    found.append(a)
                elif op == _TRIGGER:
                    stack.append(int(self.plan.trig_shape[a]))
        return sorted(found)

    def bound(self, action: int, dof: int) -> tuple[float, float] | None:
        """Bounds of every value `mapping(action, dof)` can measure (None: unmapped, or no bound
        known, e.g. through a keyframed curve): interval arithmetic over its programs, every
        rounded operation widened, for the local times `measure` samples, at each corner of
        the inputs it sweeps (so `gaze.x - 0.06 .. gaze.x + 0.06` is 0.12 wide at each). A rule
        may skip measuring a mapping whose bounds show it cannot reach what it looks for."""
        progs = self._programs(action, dof)
        if progs is None:
            return None
        channels = self.inputs_of(action, dof)
        corners = [{c: (float(row[c]), float(row[c])) for c in channels} for row in self._corners(channels)] if channels else [{}]
        low, high = math.inf, -math.inf
        for at in corners:
            lo, hi, fn = (self._bounded(p) if not self.channels(p) else self._bound(p, TIME, at) for p in progs)
            r = _apply("add", lo, _apply("mul", _apply("sub", hi, lo), fn))  # as `mapping` combines them
            if r is None:
                return None
            low, high = min(low, r[0]), max(high, r[1])
        return low, high

    def inputs_of(self, action: int, dof: int) -> list[int]:
        """The input channels a mapping reads (those `measure` sweeps; its Reach then names
        their values at its low and high)."""
        progs = self._programs(action, dof)
        return [] if progs is None else sorted({c for p in progs for c in self.channels(p)})

    def _bounded(self, p: int) -> tuple[float, float] | None:
        """`_bound` of a program that reads no input, once per program."""
        if p not in self._bounds:
            self._bounds[p] = self._bound(p, TIME, {})
        return self._bounds[p]

    def _bound(self, p: int, time: tuple[float, float], inputs: dict[int, tuple[float, float]]) -> tuple[float, float] | None:
        """[low, high] holding program p's every value for local times in `time` and input
        channels in `inputs` (else in their domains), in floating point (each rounding widens
        it); None if not known. Every interval known is finite, so no value is NaN (which
        `measure` would pass over)."""
        plan, regs = self.plan, {}
        for op, dst, a, b, c in self.programs.code[p]:
            kind, name = _KIND[op], _NAME[op]
            arg = regs.get(b if kind == "table" else a)  # a unary op's argument, a table's
            if kind == "const":
                v = float(plan.consts[a])
                r = (v, v)
            elif kind == "time":
                r = time
            elif kind == "input":
                r = inputs.get(a) or input_domain(plan, a)
            elif arg is None and (kind in ("unary", "table")):
                r = None
            elif name in _UNIT:
                r = UNIT
            elif name in ("sin", "cos"):
                r = (-1.0, 1.0)
            elif name == "trigger":  # the shape at u in [0, 1] (0 between events: its start)
                r = self._bound(int(plan.trig_shape[a]), (0.0, 1.0), inputs)
            elif kind == "table":  # a keyframed curve
                r = None
            else:
                args = [regs.get(x) for x in ((a,) if kind == "unary" else (a, b) if kind == "binary" else (a, b, c))]
                r = None if any(x is None for x in args) else _apply(name, *args)
            if r is None or not (math.isfinite(r[0]) and math.isfinite(r[1])):
                return None
            regs[dst] = r
        return regs.get(self.programs.out[p])

    def _corners(self, channels: list[int]) -> list[np.ndarray]:
        """Input rows [I] for every combination of the channels' domain ends."""
        base = np.asarray(self.plan.input_default, dtype=float)
        ends = [input_domain(self.plan, c) for c in channels]
        combos = list(itertools.product(*ends)) if channels else [()]
        if len(combos) > MAX_CORNERS:
            rng = np.random.default_rng(0)
            combos = [combos[i] for i in sorted(rng.choice(len(combos), MAX_CORNERS, replace=False))]
        rows = []
        for combo in combos:
            row = base.copy()
            row[channels] = combo
            rows.append(row)
        return rows

    def measure(self, *progs: int, combine=None) -> Reach:
        """Range of `combine(*values)` (default: the one program's value) over time and inputs."""
        channels = sorted({c for p in progs for c in self.channels(p)})
        lo, hi = np.inf, -np.inf
        at_lo: dict[str, float] = {}
        at_hi: dict[str, float] = {}
        names = self.plan.input_names
        # a program that reads no input has the same values at every corner: run once
        fixed = {p: self._values.get(self._key(p)) for p in progs if not self.channels(p)}
        for row in self._corners(channels):
            inputs = np.broadcast_to(row, (len(self.tau), len(row)))
            for p, v in fixed.items():
                if v is None:
                    fixed[p] = self.programs.run(p, self.tau, inputs)
            values = [fixed[p] if p in fixed else self._run(p, inputs) for p in progs]
            v = combine(*values) if combine is not None else values[0]
            v = np.broadcast_to(v, self.tau.shape)
            vmin, vmax = float(np.min(v)), float(np.max(v))
            used = {names[source_channel(self.plan, c)]: float(row[c]) for c in channels}
            if vmin < lo:
                lo, at_lo = vmin, used
            if vmax > hi:
                hi, at_hi = vmax, used
        return Reach(lo, hi, at_lo, at_hi)

    def _run(self, p: int, inputs: np.ndarray) -> np.ndarray:
        """Program p over the local time with these inputs; one that reads neither time nor a
        table (`gaze.x - 0.06`) has one value: computed once, as at every time."""
        if self._timeless.get(p) is None:
            self._timeless[p] = all(_KIND[row[0]] not in ("time", "table") for row in self.programs.code[p])
        if self._timeless[p]:
            return np.broadcast_to(self.programs.run(p, self.tau[:1], inputs[:1]), self.tau.shape)
        return self.programs.run(p, self.tau, inputs)

    def prefetch(self, progs: Iterable[int], keep: Iterable[int] = ()) -> None:
        """Measure together those of `progs` that read no input (their one corner: the defaults),
        for `program` to find, and run with them those of `keep` that read none, whose values
        `measure` then reads instead of running them (the function of a mapping whose LOW or
        HIGH reads an input): one `Batch` over the local time computes a subexpression they
        share (a noise table at `t`, `t / 3`) once, and gives each program exactly its
        `Programs.run` values, so each Reach is `measure`'s, bit for bit."""
        todo: dict[tuple, int] = {}
        for p in progs:
            if p >= 0 and not self.channels(p):
                key = self._key(p)
                if key not in self._measured:
                    todo.setdefault(key, p)
        kept: dict[tuple, int] = {}
        for p in keep:
            if p >= 0 and self.programs.constants[p] != self.programs.constants[p] and not self.channels(p):
                key = self._key(p)
                if key not in self._values and key not in todo:
                    kept.setdefault(key, p)
        if len(todo) + len(kept) < 2:
            return
        base = np.asarray(self.plan.input_default, dtype=float)
        inputs = np.broadcast_to(base, (len(self.tau), len(base)))
        evals = [(0, p) for p in (*todo.values(), *kept.values())]
        values = Batch(self.programs, evals).run(self.tau[None, :], inputs, np.empty((len(evals), len(self.tau))))
        for key, v in zip(todo, values):
            lo, hi = np.inf, -np.inf  # as `measure` takes them (a NaN leaves them)
            vmin, vmax = float(np.min(v)), float(np.max(v))
            if vmin < lo:
                lo = vmin
            if vmax > hi:
                hi = vmax
            self._measured[key] = Reach(lo, hi, {}, {})
        for key, v in zip(kept, values[len(todo):]):
            self._values[key] = v

    def mappings(self, pairs: list[tuple[int, int]]) -> list[Reach | None]:
        """`mapping` of each (action, dof), their functions measured together (`prefetch`)."""
        linear: list[int] = []
        keep: list[int] = []  # the input-free programs of the mappings `measure` sweeps
        for a, d in pairs:
            fn = self._linear(a, d)
            if fn is not None:
                linear.append(fn)
            elif (progs := self._programs(a, d)) is not None:
                keep.extend(progs)
        self.prefetch(linear, keep)
        return [self.mapping(a, d) for a, d in pairs]

    def _programs(self, action: int, dof: int) -> tuple[int, int, int] | None:
        """The LOW, HIGH and FUNCTION programs of that action on that DOF; None if unmapped."""
        if self._table is None:  # the plan's tables as lists: thousands of lookups, no numpy scalars
            plan = self.plan
            self._table = tuple(x.tolist() for x in (plan.action_mask, plan.action_low, plan.action_high, plan.action_func))
        mask, low, high, func = self._table
        return (low[action][dof], high[action][dof], func[action][dof]) if mask[action][dof] else None

    def _linear(self, action: int, dof: int) -> int | None:
        """The FUNCTION program of a mapping with constant LOW and HIGH (the usual case:
        linear in the function, so the function's extremes say where it goes); else None."""
        progs = self._programs(action, dof)
        if progs is None:
            return None
        constant = self.programs.constants  # NaN: not a constant
        a, b = constant[progs[0]], constant[progs[1]]
        return progs[2] if a == a and b == b else None

    def mapping(self, action: int, dof: int) -> Reach | None:
        """Where `LOW + (HIGH - LOW) * FUNCTION` of that action on that DOF goes; None if unmapped."""
        progs = self._programs(action, dof)
        if progs is None:
            return None
        lo, hi, fn = progs
        if self._linear(action, dof) is not None:
            a, b = self.programs.constant[lo], self.programs.constant[hi]
            f = self.program(fn)
            ends = sorted([(a + (b - a) * f.low, f.at_low), (a + (b - a) * f.high, f.at_high)], key=lambda e: e[0])
            return Reach(ends[0][0], ends[1][0], ends[0][1], ends[1][1])
        return self.measure(lo, hi, fn, combine=lambda a, b, f: a + (b - a) * f)

    def program(self, p: int) -> Reach:
        """One program's range, measured once per distinct program (many mappings share a function)."""
        key = self._key(p)
        if key not in self._measured:
            self._measured[key] = self.measure(p)
        return self._measured[key]

    def _key(self, p: int) -> tuple:
        """What program p computes: its instructions with constants and trigger sites spelled out
        (once per program: `prefetch` and `program` both ask)."""
        key = self._keys.get(p)
        if key is None:
            key = self._keys[p] = self._spelled(p)
        return key

    def _spelled(self, p: int) -> tuple:
        plan, rows = self.plan, []
        for op, dst, a, b, c in self.programs.code[p]:
            extra = ()
            if _KIND[op] == "const":
                extra = (float(plan.consts[a]),)
            elif op == _TRIGGER:
                extra = (float(plan.trig_rate[a]), float(plan.trig_gap[a]), float(plan.trig_length[a]),
                         int(plan.trig_seed[a]), self._key(int(plan.trig_shape[a])))
            rows.append((op, dst, a, b, c, *extra))
        return tuple(rows)


def _widened(low: float, high: float) -> tuple[float, float]:
    """[low, high] widened by a rounding of either end (and of the operation that made them)."""
    e = ROUNDING * max(abs(low), abs(high)) + 1e-300
    return low - e, high + e


def _apply(name: str, *args: tuple[float, float] | None) -> tuple[float, float] | None:
    """The interval of op `name` over argument intervals (None: unbounded or not known)."""
    if any(x is None for x in args):
        return None
    if name == "neg":
        (lo, hi), = args
        return -hi, -lo
    if name == "abs":
        (lo, hi), = args
        return (0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))), max(abs(lo), abs(hi))
    if name in ("min", "max", "clamp"):  # exact in floating point
        (alo, ahi), (blo, bhi) = args[:2]
        r = (min(alo, blo), min(ahi, bhi)) if name == "min" else (max(alo, blo), max(ahi, bhi))
        if name == "clamp":
            (clo, chi) = args[2]
            r = (min(r[0], clo), min(r[1], chi))
        return r
    if name == "add":
        (alo, ahi), (blo, bhi) = args
        return _widened(alo + blo, ahi + bhi)
    if name == "sub":
        (alo, ahi), (blo, bhi) = args
        return _widened(alo - bhi, ahi - blo)
    if name == "mul":
        (alo, ahi), (blo, bhi) = args
        products = [x * y for x in (alo, ahi) for y in (blo, bhi)]
        return _widened(min(products), max(products))
    if name == "div":
        (alo, ahi), (blo, bhi) = args
        if blo <= 0.0 <= bhi:  # a divisor that may be 0 (or near it): not bounded here
            return None
        quotients = [x / y for x in (alo, ahi) for y in (blo, bhi)]
        return _widened(min(quotients), max(quotients))
    if name == "mix":  # a + (b - a) * t, as `ops._mix` computes it
        a, b, t = args
        return _apply("add", a, _apply("mul", _apply("sub", b, a), t))
    return None
