"""Lateral inhibition, and competition between behaviours that inhibit each other.

`inhibit A -> B k` holds B down as A rises: B's activation (and presence) is
multiplied by 1 − lead·smoothstep(k·a_A). For a one-way inhibition `lead` is
always 1, the plain hold-down.

Two behaviours that inhibit each other *compete* instead of annihilating: each
inhibition of a rival pair has a lead channel in [0, 1] (a Hermite channel, so
the state stays a closed-form curve of time). Selecting a behaviour eases the
lead of its inhibitions of its rivals to 1 and of their inhibitions of it to 0,
over its own rise time: the one selected last wins, the other yields smoothly,
and once the winner is released (its activation falls) the other comes back.
The two leads of a pair always move together and sum to 1.

The order of the inhibitions (row-major over the plan's `inhibit` matrix) is
the one the compositor, the timeline and the C exporter share.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .ops import _smoothstep
from .plan import Plan


@dataclass(frozen=True)
class Inhibitions:
    source: np.ndarray  # [J] int: the inhibiting behaviour
    target: np.ndarray  # [J] int: the behaviour held down
    strength: np.ndarray  # [J] float: k
    rival: np.ndarray  # [J] bool: the reverse inhibition exists too (the pair competes)

    @classmethod
    def of(cls, plan: Plan) -> "Inhibitions":
        src, dst = np.nonzero(plan.inhibit)
        rival = plan.inhibit[dst, src] > 0.0
        return cls(src.astype(np.intp), dst.astype(np.intp), plan.inhibit[src, dst].astype(np.float64), rival)

    @cached_property
    def distinct_targets(self) -> bool:
        """No behaviour is held down by two inhibitions."""
        return len(set(self.target.tolist())) == len(self.target)  # (np.unique would import numpy.ma: ~30 ms)

    def __len__(self) -> int:
        return len(self.source)

    def leads_on_select(self, b: int) -> tuple[np.ndarray, np.ndarray]:
        """The lead channels a selection of behaviour b moves, and their targets."""
        won = self.rival & (self.source == b)
        lost = self.rival & (self.target == b)
        idx = np.flatnonzero(won | lost)
        return idx, won[idx].astype(np.float64)

    def factor(self, act: np.ndarray, lead: np.ndarray) -> np.ndarray | None:
        """Per behaviour, the factor its inhibitors hold it down by ([N, B]), or None.

        Every factor comes from the activations before any is applied."""
        if not len(self):
            return None
        factor = np.ones_like(act)
        if self.distinct_targets:  # one inhibitor per held behaviour: all at once
            hold = _smoothstep(self.strength * act[:, self.source])
            if self.rival.any():
                hold[:, self.rival] = lead[:, self.rival] * hold[:, self.rival]
            factor[:, self.target] = 1.0 - hold  # = 1 · (1 − hold), exactly
            return factor
        for j in range(len(self)):
            hold = _smoothstep(self.strength[j] * act[:, self.source[j]])
            if self.rival[j]:
                hold = lead[:, j] * hold
            factor[:, self.target[j]] *= 1.0 - hold
        return factor
