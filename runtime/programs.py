"""Executes compiled expression programs over arrays of time (never eval).

Each program is a few register instructions (see `ops.py`). Constant programs
(most LOW/HIGH values) are folded once at load time.
"""
from __future__ import annotations

from typing import Generator

import numpy as np

from . import noise as noise_mod
from .keyframes import evaluate as keys_at
from .ops import OPS
from .plan import Plan
from .staged import drain
from .trigger import TriggerEvents

_KIND = [op.kind for op in OPS]
_FN = [op.fn for op in OPS]
_NOISE = next(i for i, op in enumerate(OPS) if op.name == "noise")
_TRIGGER = next(i for i, op in enumerate(OPS) if op.name == "trigger")
_KEYS = next(i for i, op in enumerate(OPS) if op.name == "keys")
_DIV = next(i for i, op in enumerate(OPS) if op.name == "div")
# row kinds of a specialized program (Programs._specialize), hottest first
_K_BINARY, _K_UNARY, _K_CONST, _K_TIME, _K_NOISE, _K_INPUT, _K_TRIGGER, _K_TERNARY, _K_KEYS = range(9)
_K_OF = {"binary": _K_BINARY, "unary": _K_UNARY, "time": _K_TIME, "input": _K_INPUT, "ternary": _K_TERNARY}
# A node's weight in `Batch.run_staged`'s runs: ~1.5 µs of arithmetic is 1; a constant or
# a time costs ~nothing, a noise lookup ~12 µs, a trigger (its events and shape) ~30 µs.
_WEIGHT = {_K_CONST: 0, _K_TIME: 0, _K_INPUT: 0, _K_NOISE: 8, _K_TRIGGER: 20, _K_KEYS: 12}
STAGE_WEIGHT = 48  # ~70 µs of nodes between pauses
BUILD_STAGE = 8  # programs numbered between pauses of a staged build (~0.1 ms)


class Programs:
    """The plan's programs, bound to one run seed (noise tables, trigger events)."""

    def __init__(self, plan: Plan, seed: int = 0):
        self.plan = plan
        self.tables = [noise_mod.gradients(seed, int(s)) for s in plan.noise_seed]
        self.triggers = [
            TriggerEvents(plan.trig_rate[g], plan.trig_gap[g], plan.trig_length[g], seed, int(plan.trig_seed[g]))
            for g in range(len(plan.trig_rate))
        ]
        self.curves = [plan.curve(k) for k in range(len(plan.key_start))]  # (knots, coef, period)
        rows = [tuple(r) for r in plan.code.tolist()]  # Python ints, converted in one call
        self.code = [rows[s : s + n] for s, n in zip(plan.prog_start.tolist(), plan.prog_len.tolist())]
        self.out = [int(r) for r in plan.prog_out]
        self.nreg = [int(n) for n in plan.prog_nreg]
        # constant programs: value, else NaN
        self.constant = np.full(len(self.code), np.nan)
        for p, code in enumerate(self.code):
            if len(code) == 1 and _KIND[code[0][0]] == "const":
                self.constant[p] = plan.consts[code[0][2]]
        self.uses_inputs = [any(_KIND[row[0]] == "input" for row in code) for code in self.code]
        self._stacks: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}  # prepared noise tables
        self._fast = [self._specialize(code) for code in self.code]
        self.constants = self.constant.tolist()  # the same, as floats (NaN: not a constant)

    def has_stack(self, which: tuple[int, ...]) -> bool:
        """Whether `stacked_tables(which)` is made already."""
        return which in self._stacks

    def stacked_tables(self, which: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
        """Noise tables `which` stacked [K, PERIOD + 1] (one table: itself), prepared for
        `noise.noise_prepared`."""
        t = self._stacks.get(which)
        if t is None:
            grad = self.tables[which[0]] if len(which) == 1 else np.stack([self.tables[a] for a in which])
            t = self._stacks[which] = noise_mod.prepare(grad)
        return t

    def _specialize(self, code: list[tuple[int, ...]]) -> list[tuple]:
        """The program as (kind, fn, dst, a, b, c) rows for `run`: constants become Python
        floats (numpy broadcasts them, no per-call array), and a division by a nonzero
        constant is a plain np.divide (the 0-guard of `div` only matters for a 0 divisor).
        The same IEEE operations on the same values: results are unchanged."""
        consts, rows, known = self.plan.consts, [], {}
        for op, dst, a, b, c in code:
            kind = _KIND[op]
            if kind == "const":
                known[dst] = float(consts[a])
                rows.append((_K_CONST, None, dst, known[dst], 0, 0))
                continue
            known.pop(dst, None)
            if op == _DIV and known.get(b, 0.0) != 0.0:
                rows.append((_K_BINARY, np.divide, dst, a, b, c))
            elif kind in _K_OF:
                rows.append((_K_OF[kind], _FN[op], dst, a, b, c))
            elif op == _NOISE:
                rows.append((_K_NOISE, self.stacked_tables((a,)), dst, a, b, c))  # prepared once
            elif op == _KEYS:
                rows.append((_K_KEYS, self.curves[a], dst, a, b, c))
            else:  # trigger
                rows.append((_K_TRIGGER, None, dst, a, b, c))
        return rows

    def run(self, p: int, tau: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Program p at local times tau[N], with input channels inputs[N, I]."""
        c = self.constant[p]
        if c == c:  # not NaN: a constant
            return np.full(tau.shape, c)
        regs: list = [None] * self.nreg[p]
        noise = noise_mod.noise_prepared
        for kind, fn, dst, a, b, cc in self._fast[p]:
            if kind == _K_BINARY:
                regs[dst] = fn(regs[a], regs[b])
            elif kind == _K_UNARY:
                regs[dst] = fn(regs[a])
            elif kind == _K_CONST:
                regs[dst] = a  # a float: broadcast by the ops that read it
            elif kind == _K_TIME:
                regs[dst] = tau
            elif kind == _K_NOISE:
                regs[dst] = noise(fn[0], fn[1], regs[b])
            elif kind == _K_INPUT:
                regs[dst] = inputs[:, a]
            elif kind == _K_KEYS:
                regs[dst] = keys_at(*fn, regs[b])
            elif kind == _K_TRIGGER:
                u = self.triggers[a].phase(regs[b])
                regs[dst] = self.run(int(self.plan.trig_shape[a]), u, inputs)
            else:  # ternary
                regs[dst] = fn(regs[a], regs[b], regs[cc])
        out = regs[self.out[p]]
        if np.ndim(out) == 0:  # a constant the compiler did not fold: as an array, like the rest
            return np.full(tau.shape, float(out))
        return out


class Batch:
    """Several programs, each on one of several clocks, evaluated together.

    evals: (clock, program) pairs; `run(taus, inputs)` gives their values [E, N] for clock
    times taus [J, N].  The programs are merged into one list of operations by value
    numbering, so a subexpression common to several (`t / 3` on one clock, an input) is
    computed once, and noise lookups of one argument in several tables are one lookup
    (`noise.noise` of stacked tables).  The same IEEE operations on the same values as
    `Programs.run` of each: the results are identical.
    """

    def __init__(self, programs: Programs, evals: list[tuple[int, int]]) -> None:
        drain(self._build(programs, evals))

    @classmethod
    def staged(cls, programs: Programs, evals: list[tuple[int, int]]) -> Generator[None, None, "Batch"]:
        """`Batch(programs, evals)` built in stages of ~0.1 ms (a plan built ahead in a live
        frame's spare time: a big one is ~1 ms of numbering): the same object."""
        batch = cls.__new__(cls)
        yield from batch._build(programs, evals)
        return batch

    def _build(self, programs: Programs, evals: list[tuple[int, int]]) -> Generator[None, None, None]:
        self.programs = programs
        numbers: dict[tuple, int] = {}
        nodes: list[list] = []

        def number(key: tuple, row: list) -> int:
            vn = numbers.get(key)
            if vn is None:
                vn = numbers[key] = len(nodes)
                row[2] = vn
                nodes.append(row)
            return vn

        self.outputs: list[int] = []
        constant = programs.constants
        for e, (j, p) in enumerate(evals):
            if e and e % BUILD_STAGE == 0:
                yield
            c = constant[p]
            if c == c:
                self.outputs.append(number(("const", float(c)), [_K_CONST, None, 0, float(c), 0, 0]))
                continue
            reg: dict[int, int] = {}
            for kind, fn, dst, a, b, cc in programs._fast[p]:
                if kind == _K_CONST:
                    reg[dst] = number(("const", a), [kind, None, 0, a, 0, 0])
                elif kind == _K_TIME:
                    reg[dst] = number(("time", j), [kind, None, 0, j, 0, 0])
                elif kind == _K_INPUT:
                    reg[dst] = number(("input", a), [kind, None, 0, a, 0, 0])
                elif kind == _K_NOISE:
                    reg[dst] = number(("noise", a, reg[b]), [kind, a, 0, 0, reg[b], ()])
                elif kind == _K_TRIGGER:
                    reg[dst] = number(("trigger", a, reg[b]), [kind, None, 0, a, reg[b], 0])
                elif kind == _K_KEYS:
                    reg[dst] = number(("keys", a, reg[b]), [kind, fn, 0, a, reg[b], 0])
                else:  # unary, binary, ternary: by the function and the operands' numbers
                    args = (reg[a], reg.get(b, -1) if kind != _K_UNARY else -1, reg.get(cc, -1) if kind == _K_TERNARY else -1)
                    reg[dst] = number((kind, fn) + args, [kind, fn, 0, *args])
            self.outputs.append(reg[programs.out[p]])
        yield
        # noise of one argument in several tables: the first lookup does all of them
        first: dict[int, list] = {}
        keep = []
        for row in nodes:
            if row[0] == _K_NOISE:
                lead = first.setdefault(row[4], row)
                lead[5] = lead[5] + ((row[1], row[2]),)
                if lead is not row:
                    continue
            keep.append(row)
        for row in keep:
            if row[0] == _K_NOISE:
                which = tuple(a for a, _ in row[5])
                if not programs.has_stack(which):
                    yield  # a new stack of noise tables (~0.1 ms each): a stage of its own
                row[1] = programs.stacked_tables(which)
                row[5] = tuple(vn for _, vn in row[5])
        yield
        self.nodes = [tuple(r) for r in keep]
        self.size = len(nodes)
        # the nodes in runs of about STAGE_WEIGHT (a lookup weighs more than arithmetic):
        # `run_staged` pauses between runs
        self.runs: list[list[tuple]] = [[]]
        weight = 0
        for row in self.nodes:
            if weight >= STAGE_WEIGHT:
                self.runs.append([])
                weight = 0
            self.runs[-1].append(row)
            weight += _WEIGHT.get(row[0], 1)

    def run(self, taus: np.ndarray, inputs: np.ndarray | None, out: np.ndarray) -> np.ndarray:
        """The values [E, N] into `out`, at clock times taus [J, N] with inputs [N, I]."""
        return drain(self.run_staged(taus, inputs, out))

    def run_staged(self, taus: np.ndarray, inputs: np.ndarray | None, out: np.ndarray) -> Generator[None, None, np.ndarray]:
        """`run`, pausing (yield) between runs of nodes of ~0.1 ms: a real-time caller spreads
        one evaluation over several frames (runtime/staged.py).  Returns the values."""
        regs: list = [None] * self.size
        noise = noise_mod.noise_prepared
        for nodes in self.runs:
            yield  # (the first too: what the caller did before, a block's phases, is a stage)
            self._run(nodes, regs, taus, inputs, noise)
        for e, vn in enumerate(self.outputs):
            out[e] = regs[vn]  # a constant (a float) fills its row
        return out

    def _run(self, nodes: list[tuple], regs: list, taus: np.ndarray, inputs: np.ndarray | None, noise) -> None:
        for kind, fn, dst, a, b, cc in nodes:
            if kind == _K_BINARY:
                regs[dst] = fn(regs[a], regs[b])
            elif kind == _K_UNARY:
                regs[dst] = fn(regs[a])
            elif kind == _K_CONST:
                regs[dst] = a
            elif kind == _K_TIME:
                regs[dst] = taus[a]
            elif kind == _K_NOISE:
                if len(cc) == 1:
                    regs[dst] = noise(fn[0], fn[1], regs[b])
                else:
                    rows = noise(fn[0], fn[1], regs[b])
                    for k, vn in enumerate(cc):
                        regs[vn] = rows[k]
            elif kind == _K_INPUT:
                regs[dst] = inputs[:, a]
            elif kind == _K_KEYS:
                regs[dst] = keys_at(*fn, regs[b])
            elif kind == _K_TRIGGER:
                u = self.programs.triggers[a].phase(regs[b])
                regs[dst] = self.programs.run(int(self.programs.plan.trig_shape[a]), u, inputs)
            else:  # ternary
                regs[dst] = fn(regs[a], regs[b], regs[cc])
