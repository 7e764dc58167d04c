"""The Motion Compositor: actions and their weights → one target per DOF.

Per DOF j, exactly the paper's convex sum with channel masks:

    x_j = Σ_a mask[a,j]·w_a·v[a,j]  /  Σ_a mask[a,j]·w_a

where v[a,j] = LOW + (HIGH − LOW)·f(phase_a).

That sum is scale-free in the weights, so it cannot by itself say how far a
DOF should leave its rest pose while a behaviour fades in or out. Each
behaviour therefore also has a *presence* π_b (0 → 1, eased like its
activation), and a DOF's coverage is κ_j = sat(Σ_b π_b·covers[b,j]) with
sat(u) = 1 − (1 − u)² on [0, 1], 1 above (C¹). The output is
rest_j + κ_j·(x_j − rest_j): exactly the paper's x_j whenever the DOF is fully
covered (κ = 1, as in a cross-fade between two behaviours, whose presences sum
to 1), and an ease to or from rest — never a jump — otherwise. A DOF no
weighted action covers sits at rest.

Behaviour activations become action weights through the behaviour weight
matrix, after lateral inhibition: an inhibitor A with strength k multiplies B's
activation (and presence) by 1 − lead·smoothstep(k·a_A), a smooth (C¹) hold-down;
two behaviours that inhibit each other compete through the lead (inhibition.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Generator

import numpy as np

from .inhibition import Inhibitions
from .ops import _smoothstep
from .plan import N_BANDS, Plan
from .programs import Batch, Programs
from .staged import drain
from .timeline import Dynamics

FILTER_START = 0.5  # seconds over which filter gains ease in from 1 at t = 0


def _saturate(u: np.ndarray) -> np.ndarray:
    u = np.minimum(u, 1.0)
    return 1.0 - (1.0 - u) * (1.0 - u)


@dataclass
class Frames:
    x: np.ndarray  # [N, D] DOF targets before the filterbank
    activations: np.ndarray  # [N, B] effective behaviour activations (after inhibition)
    gains: np.ndarray | None  # [N, 8] filterbank gains, None when no filter is involved


class _ActionTable:
    """Per action: its DOFs and program ids, with constant LOW/HIGH pre-folded."""

    __slots__ = ("dofs", "funcs", "low", "high", "low_const", "high_const", "const_lohi")

    def __init__(self, plan: Plan, programs: Programs, a: int):
        self.dofs = np.flatnonzero(plan.action_mask[a])
        self.funcs = [int(plan.action_func[a, d]) for d in self.dofs]
        self.low = [int(plan.action_low[a, d]) for d in self.dofs]
        self.high = [int(plan.action_high[a, d]) for d in self.dofs]
        self.low_const = programs.constant[self.low] if self.low else np.zeros(0)
        self.high_const = programs.constant[self.high] if self.high else np.zeros(0)
        self.const_lohi = bool(np.all(np.isfinite(self.low_const)) and np.all(np.isfinite(self.high_const)))


class Compositor:
    def __init__(self, plan: Plan, programs: Programs):
        self.plan, self.programs = plan, programs
        self.actions = [_ActionTable(plan, programs, a) for a in range(plan.n_actions)]
        self.inhibitions = Inhibitions.of(plan)
        self.weights = plan.behaviour_weights
        # covers[b, j]: behaviour b weights some action that maps DOF j
        self.covers = ((plan.behaviour_weights > 0).astype(np.float64) @ plan.action_mask.astype(np.float64) > 0).astype(np.float64)
        self.rest = plan.dof_rest.astype(np.float64)
        F = len(plan.filter_names)
        self.filter_delta = plan.filter_gains - 1.0 if F else np.zeros((0, N_BANDS + 1))
        self.behaviour_filter = np.zeros((plan.n_behaviours, F))
        for b, f in enumerate(plan.behaviour_filter):
            if f >= 0:
                self.behaviour_filter[b, f] = 1.0
        self.any_behaviour_filter = bool(np.any(plan.behaviour_filter >= 0))
        self.nonfinite = 0  # targets replaced because an expression overflowed (reported by run)
        self.any_inputs = any(programs.uses_inputs)  # else skip evaluating input channels
        self._layouts: dict[tuple, _Layout] = {}
        self.plans_built = 0  # evaluation plans (layouts) built so far: a diagnostic
        self._memos: list[tuple[Dynamics, _Steady]] = []

    def effective(self, dyn: Dynamics, t: np.ndarray) -> np.ndarray:
        """Behaviour activations at times t after inhibition ([N, B])."""
        act = dyn.activations(t)
        factor = self.inhibitions.factor(act, dyn.leads(t))
        return act if factor is None else act * factor

    def frames(self, dyn: Dynamics, t: np.ndarray, filtering: bool) -> Frames:
        return drain(self.frames_staged(dyn, t, filtering))  # (floating-point warnings off)

    def frames_staged(self, dyn: Dynamics, t: np.ndarray, filtering: bool) -> Generator[None, None, Frames]:
        """`frames`, in stages of ~0.1 ms (runtime/staged.py; run them with numpy's
        floating-point warnings off, as `Staged` does)."""
        fr = yield from self._frames(dyn, t, filtering)
        bad = ~np.isfinite(fr.x)
        if bad.any():  # an expression overflowed: that DOF holds its rest pose for the frame
            self.nonfinite += int(bad.sum())
            fr.x = np.where(bad, self.rest, fr.x)
        return fr

    def _steady(self, dyn: Dynamics) -> "_Steady":
        """What does not change over a block of `dyn` once its behaviours have settled
        (the few states in use are kept: a block, a look-ahead and a rebuild each ask)."""
        for d, m in self._memos:
            if d is dyn:
                return m
        m = _Steady(dyn)
        self._memos = [(dyn, m)] + self._memos[:7]
        return m

    def _frames(self, dyn: Dynamics, t: np.ndarray, filtering: bool) -> Generator[None, None, Frames]:
        N, D = len(t), len(self.rest)
        # Between commands most blocks see settled behaviours: weights are then
        # one row for the whole block, computed once per state.
        memo = self._steady(dyn)
        steady = N > 1 and t[0] >= memo.since
        act, presence, w, active, kappa = yield from self._weights_staged(dyn, t, memo, steady)
        if not (steady and memo.w is not None and memo.lay is not None):  # weights were computed: a stage of their own
            yield
        # sums kept DOF-major ([D, N]) so each mapping adds into one contiguous row
        num = np.zeros((D, N))
        den = np.zeros((D, 1 if steady else N))
        if len(active):
            phases = dyn.phases(t, active)
            inputs = dyn.inp.position(t) if self.any_inputs else None
            lay = yield from self._plan_staged(dyn, t, memo, steady, active)
            yield from self._accumulate(lay, phases, inputs, w[:, active], steady, num, den)
        # the paper's convex sum; a DOF no weighted action covers sits at rest
        if steady:  # one row of weights: divide the sums in place
            covered = den[:, 0] > 0.0
            x = num
            x[covered] /= den[covered]
            x[~covered] = self.rest[~covered, None]
        else:
            x = np.empty((D, N))
            x[:] = self.rest[:, None]
            np.divide(num, den, out=x, where=den > 0.0)
        x = x.T  # a view: the caller copies it once into its own frame buffer
        if not np.all(kappa >= 1.0):
            x = np.where(kappa >= 1.0, x, self.rest + kappa * (x - self.rest))
        if steady:
            act = np.broadcast_to(act, (N, act.shape[1]))
        gains = None
        if filtering and steady and t[0] >= memo.gains_from:  # weights and filter blend settled
            if memo.gains is None:
                memo.gains = self._gains(dyn, t[:1], act[:1])
            gains = np.broadcast_to(memo.gains, (N, memo.gains.shape[1]))
        elif filtering:
            gains = self._gains(dyn, t, act)
        return Frames(x, act, gains)

    def _weights_staged(self, dyn: Dynamics, t: np.ndarray, memo: "_Steady", steady: bool) -> Generator[None, None, tuple]:
        """Activations, presences, action weights, active actions and coverage at times t
        (one row of each for a settled block, kept in `memo`); a pause between the channels
        and what they weigh (a moving state's are ~0.2 ms together)."""
        if steady and memo.w is not None:
            return memo.act, memo.presence, memo.w, memo.active, memo.kappa
        ts = t[:1] if steady else t
        act = dyn.activations(ts)
        if not steady:
            yield
        presence = dyn.presences(ts)
        if not steady:
            yield
        factor = self.inhibitions.factor(act, dyn.leads(ts))
        if factor is not None:
            act, presence = act * factor, presence * factor
        w = act @ self.weights  # [N or 1, A]
        active = np.flatnonzero(w.max(axis=0, initial=0.0) > 0.0)
        kappa = _saturate(presence @ self.covers)  # [N or 1, D]
        if steady:
            memo.keep(act, presence, w, active, kappa)
        return act, presence, w, active, kappa

    def _plan_staged(self, dyn: Dynamics, t: np.ndarray, memo: "_Steady", steady: bool,
                     active: np.ndarray) -> Generator[None, None, "_Layout"]:
        """The evaluation plan of a block at times t whose active actions are `active`: a
        new one (foresight did not build it ahead) built whole in a stage of its own,
        ~0.2-0.8 ms. In stages it came late in the block's (~10 more), which the block
        after a command, due a few frames later, then had to run several a frame."""
        if steady and memo.lay is not None and t[0] >= memo.clocks_from:
            return memo.lay
        clocks, settled = self._clocks(dyn, t, memo, active)
        new = not self.has_plan((active, clocks))
        if new:
            yield
        lay = drain(self._layout_staged(active, clocks))
        if new:
            yield
        if steady and settled:
            memo.lay, memo.clocks_from = lay, float(memo.warp_end[active].max())
        return lay

    def _clocks(self, dyn: Dynamics, t: np.ndarray, memo: "_Steady", active: np.ndarray) -> tuple[tuple, bool]:
        """The clocks of the active actions over a block from t[0], and whether they have all settled.

        Actions whose phases are identical (same tempo and cycle count, no tempo warp
        under way) share every function evaluation: a distinct function is evaluated
        once per distinct phase, not once per action or mapping."""
        settled = (memo.warp_end[active] <= t[0]).tolist()
        tempo, cycles = dyn.tempo[active].tolist(), dyn.cycles[active].tolist()
        clocks = tuple((tempo[j], cycles[j]) if settled[j] else ("action", int(a)) for j, a in enumerate(active))
        return clocks, all(settled)

    def plan_key(self, dyn: Dynamics, start: float, n: int, rate: float) -> tuple | None:
        """What names the evaluation plan the n-frame block of `dyn` from time `start` will
        use (None: it evaluates nothing).  The first part of `prepare`: `build_plan` of
        the key is the second.  `dyn` is not remembered."""
        return drain(self.plan_key_staged(dyn, start, n, rate))

    def plan_key_staged(self, dyn: Dynamics, start: float, n: int, rate: float) -> Generator[None, None, tuple | None]:
        """`plan_key` in stages (its weights'; runtime/staged.py)."""
        memo = _Steady(dyn)  # not kept: `dyn` may be hypothetical
        t = start + np.arange(n, dtype=np.float64) / rate
        steady = n > 1 and t[0] >= memo.since
        active = (yield from self._weights_staged(dyn, t, memo, steady))[3]
        if not len(active):
            return None
        return (active, self._clocks(dyn, t, memo, active)[0])

    def has_plan(self, key: tuple) -> bool:
        active, clocks = key
        return (active.tobytes(), clocks) in self._layouts

    def build_plan(self, key: tuple) -> None:
        """Build (or refresh in the cache) the plan `plan_key` named: ~0.2-1.7 ms."""
        drain(self.build_plan_staged(key))

    def build_plan_staged(self, key: tuple) -> Generator[None, None, None]:
        """`build_plan` in stages of ~0.1 ms (a quiet frame's spare time, frame after frame)."""
        yield from self._layout_staged(*key)

    def prepare(self, dyn: Dynamics, start: float, n: int, rate: float) -> None:
        """Build ahead the evaluation plan the n-frame block of `dyn` from time `start`
        will use (a state a live command may lead to, asked in a quiet frame).  A new plan
        costs ~0.1-0.4 ms (programs merged, noise tables stacked); built ahead, the step
        that takes the command in finds it cached.  Changes no output (plans are a
        cache), and `dyn` is not remembered."""
        key = self.plan_key(dyn, start, n, rate)
        if key is not None:
            self.build_plan(key)

    def _gains(self, dyn: Dynamics, t: np.ndarray, act: np.ndarray) -> np.ndarray:
        """Filterbank gains [N, 8] at times t, behaviour activations act [N, B]."""
        N = len(t)
        mix = dyn.filt.position(t)
        if self.any_behaviour_filter:
            mix = mix + act @ self.behaviour_filter
        if len(t) and t[0] < FILTER_START:
            # a zero-delay bank averages seconds of *future* motion: ease it in from
            # t = 0 so the first frame is exactly the unfiltered start (the rest pose)
            mix = mix * _smoothstep(t / FILTER_START)[:, None]
        return 1.0 + mix @ self.filter_delta if len(self.filter_delta) else np.ones((N, N_BANDS + 1))

    def _layout_staged(self, active: np.ndarray, clocks: tuple) -> Generator[None, None, "_Layout"]:
        """`_layout`, a new plan built in stages of ~0.1 ms (a cached one at once)."""
        key = (active.tobytes(), clocks)
        lay = self._layouts.pop(key, None)
        if lay is None:
            lay = yield from _Layout.staged(self, active, clocks)
            self.plans_built += 1
            # one built in between (a block's, while this one was foreseen) is the same plan
            self._layouts.pop(key, None)
            if len(self._layouts) >= 64:  # a long live session sees many: drop the least recently used
                del self._layouts[next(iter(self._layouts))]
        self._layouts[key] = lay  # now the most recent
        return lay

    def _accumulate(self, lay: "_Layout", phases, inputs, w, steady: bool, num, den) -> Generator[None, None, None]:
        """num[d] = Σ w·v and den[d] = Σ w over the mappings on DOF d, in action order
        (the same additions as one mapping at a time: padding rows add an exact 0)."""
        N = phases.shape[0]
        cols = np.ascontiguousarray(phases.T)  # each clock's phases contiguous
        R = yield from lay.batch.run_staged(cols, inputs, np.empty((len(lay.evals), N)))
        yield
        M = len(lay.func)
        v = np.empty((M + 1, N))
        v[M] = 0.0
        vm = v[:M]
        R.take(lay.func, axis=0, out=vm)  # each mapping's function row
        vm *= lay.span  # v = LOW + (HIGH - LOW)·f, constant LOW and HIGH pre-folded
        vm += lay.low
        if len(lay.var_rows):  # rows with a LOW or HIGH that moves: those rows again, in full
            n = len(lay.var_rows)
            lo, hi = np.empty((n, N)), np.empty((n, N))
            lo[:], hi[:] = lay.var_low, lay.var_high
            lo[lay.low_rows], hi[lay.high_rows] = R[lay.low_evals], R[lay.high_evals]
            hi -= lo
            hi *= R[lay.func[lay.var_rows]]
            hi += lo
            v[lay.var_rows] = hi
        yield
        wz = np.empty((M + 1, 1 if steady else N))
        wz[M] = 0.0
        wz[:M] = w[0, lay.col][:, None] if steady else w[:, lay.col].T
        v[:M] *= wz[:M]
        num[lay.dofs] = v[lay.slots].sum(axis=0)
        if not steady:
            yield
        den[lay.dofs] = wz[lay.slots].sum(axis=0)


class _Steady:
    """One state's settled block: its behaviours' rows (the same at every time from
    `since` on), and from when its clocks and filter gains stop moving too."""

    __slots__ = ("since", "act", "presence", "w", "active", "kappa", "warp_end", "lay", "clocks_from", "gains_from", "gains")

    def __init__(self, dyn: Dynamics) -> None:
        ends = [ch.t0 + ch.dur for ch in (dyn.act, dyn.presence, dyn.lead)]
        self.since = max((float(e.max()) for e in ends if len(e)), default=-np.inf)
        self.act = self.presence = self.w = self.active = self.kappa = self.lay = self.gains = None
        self.warp_end = dyn.phase_err.t0 + dyn.phase_err.dur
        self.clocks_from = np.inf
        filt = dyn.filt.t0 + dyn.filt.dur
        self.gains_from = max(FILTER_START, float(filt.max()) if len(filt) else -np.inf)

    def keep(self, act, presence, w, active, kappa) -> None:
        self.act, self.presence, self.w, self.active, self.kappa = act, presence, w, active, kappa


class _Layout:
    """Where each active mapping's value comes from, for one set of active actions on
    one set of clocks: the distinct (phase column, program) evaluations, each mapping's
    function row and LOW/HIGH, and per covered DOF its mappings in action order."""

    __slots__ = ("evals", "func", "col", "low", "span", "var_rows", "var_low", "var_high",
                 "low_rows", "low_evals", "high_rows", "high_evals", "dofs", "slots", "batch")

    def __init__(self, comp: "Compositor", active: np.ndarray, clocks: tuple) -> None:
        drain(self._build(comp, active, clocks))

    @classmethod
    def staged(cls, comp: "Compositor", active: np.ndarray, clocks: tuple) -> Generator[None, None, "_Layout"]:
        """`_Layout(comp, active, clocks)` in stages of ~0.1 ms: the same object."""
        lay = cls.__new__(cls)
        yield from lay._build(comp, active, clocks)
        return lay

    def _build(self, comp: "Compositor", active: np.ndarray, clocks: tuple) -> Generator[None, None, None]:
        index: dict[tuple, int] = {}
        self.evals: list[tuple[int, int]] = []

        def ev(j: int, p: int) -> int:
            k = (clocks[j], p)
            if k not in index:
                index[k] = len(self.evals)
                self.evals.append((j, p))
            return index[k]

        per_dof: dict[int, list[int]] = {}
        func, col, lows, highs = [], [], [], []
        for j, a in enumerate(active):
            if j and j % 8 == 0:
                yield
            tab = comp.actions[a]
            for i, d in enumerate(tab.dofs):
                per_dof.setdefault(int(d), []).append(len(func))
                func.append(ev(j, tab.funcs[i]))
                col.append(j)
                lows.append((tab.low_const[i], tab.low[i], j))
                highs.append((tab.high_const[i], tab.high[i], j))
        self.func, self.col = np.array(func, dtype=np.intp), np.array(col, dtype=np.intp)
        low_c = np.array([c for c, _, _ in lows])
        high_c = np.array([c for c, _, _ in highs])
        self.low, self.span = low_c[:, None], (high_c - low_c)[:, None]  # NaN where one moves
        yield
        var = np.flatnonzero(~(np.isfinite(low_c) & np.isfinite(high_c)))
        self.var_rows = var
        self.var_low, self.var_high = low_c[var][:, None], high_c[var][:, None]
        # within the moving rows: which LOW / HIGH are programs, and their evaluations
        at = [(r, ev(lows[m][2], lows[m][1])) for r, m in enumerate(var) if not np.isfinite(low_c[m])]
        self.low_rows = np.array([r for r, _ in at], dtype=np.intp)
        self.low_evals = np.array([e for _, e in at], dtype=np.intp)
        at = [(r, ev(highs[m][2], highs[m][1])) for r, m in enumerate(var) if not np.isfinite(high_c[m])]
        self.high_rows = np.array([r for r, _ in at], dtype=np.intp)
        self.high_evals = np.array([e for _, e in at], dtype=np.intp)
        self.dofs = np.array(sorted(per_dof), dtype=np.intp)
        yield
        self.batch = yield from Batch.staged(comp.programs, self.evals)
        depth = max((len(r) for r in per_dof.values()), default=0)
        self.slots = np.full((depth, len(self.dofs)), len(func), dtype=np.intp)  # that row: an exact 0
        for c, d in enumerate(self.dofs):
            rows = per_dof[int(d)]
            self.slots[: len(rows), c] = rows
