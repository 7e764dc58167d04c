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

import numpy as np

from .inhibition import Inhibitions
from .ops import _smoothstep
from .plan import N_BANDS, Plan
from .programs import Programs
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

    def effective(self, dyn: Dynamics, t: np.ndarray) -> np.ndarray:
        """Behaviour activations at times t after inhibition ([N, B])."""
        act = dyn.activations(t)
        factor = self.inhibitions.factor(act, dyn.leads(t))
        return act if factor is None else act * factor

    def frames(self, dyn: Dynamics, t: np.ndarray, filtering: bool) -> Frames:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            fr = self._frames(dyn, t, filtering)
        bad = ~np.isfinite(fr.x)
        if bad.any():  # an expression overflowed: that DOF holds its rest pose for the frame
            self.nonfinite += int(bad.sum())
            fr.x = np.where(bad, self.rest, fr.x)
        return fr

    def _frames(self, dyn: Dynamics, t: np.ndarray, filtering: bool) -> Frames:
        N, D = len(t), len(self.rest)
        # Between commands most blocks see settled behaviours: weights are then
        # one row for the whole block, computed once.
        steady = N > 1 and dyn.act.settled_by(t[0]) and dyn.presence.settled_by(t[0]) and dyn.lead.settled_by(t[0])
        ts = t[:1] if steady else t
        act = dyn.activations(ts)
        presence = dyn.presences(ts)
        factor = self.inhibitions.factor(act, dyn.leads(ts))
        if factor is not None:
            act, presence = act * factor, presence * factor
        w = act @ self.weights  # [N or 1, A]
        # sums kept DOF-major ([D, N]) so each mapping adds into one contiguous row
        num = np.zeros((D, N))
        den = np.zeros((D, 1 if steady else N))
        active = np.flatnonzero(w.max(axis=0, initial=0.0) > 0.0)
        if len(active):
            phases = dyn.phases(t, active)
            inputs = dyn.inp.position(t) if self.any_inputs else None
            # Actions whose phases are identical (same tempo and cycle count, no tempo
            # warp under way) share every function evaluation: a distinct function is
            # evaluated once per distinct phase, not once per action or mapping.
            err = dyn.phase_err
            settled = err.t0[active] + err.dur[active] <= t[0]
            cache: dict[tuple, np.ndarray] = {}
            for j, a in enumerate(active):
                clock = (float(dyn.tempo[a]), float(dyn.cycles[a])) if settled[j] else ("action", int(a))
                wa = w[0, a] if steady else np.ascontiguousarray(w[:, a])
                self._accumulate(self.actions[a], phases[:, j], inputs, wa, num, den, cache, clock)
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
        kappa = _saturate(presence @ self.covers)  # [N or 1, D]
        if not np.all(kappa >= 1.0):
            x = np.where(kappa >= 1.0, x, self.rest + kappa * (x - self.rest))
        if steady:
            act = np.broadcast_to(act, (N, act.shape[1]))
        gains = None
        if filtering:
            mix = dyn.filt.position(t)
            if self.any_behaviour_filter:
                mix = mix + act @ self.behaviour_filter
            if len(t) and t[0] < FILTER_START:
                # a zero-delay bank averages seconds of *future* motion: ease it in from
                # t = 0 so the first frame is exactly the unfiltered start (the rest pose)
                mix = mix * _smoothstep(t / FILTER_START)[:, None]
            gains = 1.0 + mix @ self.filter_delta if len(self.filter_delta) else np.ones((N, N_BANDS + 1))
        return Frames(x, act, gains)

    def _accumulate(self, tab: _ActionTable, tau, inputs, wa, num, den, cache: dict, clock: tuple) -> None:
        run = self.programs.run
        for j, d in enumerate(tab.dofs):
            p = tab.funcs[j]
            f = cache.get((clock, p))
            if f is None:
                f = cache[(clock, p)] = run(p, tau, inputs)
            if tab.const_lohi:
                lo, hi = tab.low_const[j], tab.high_const[j]
            else:
                lo, hi = run(tab.low[j], tau, inputs), run(tab.high[j], tau, inputs)
            v = lo + (hi - lo) * f
            v *= wa
            num[d] += v
            den[d] += wa
