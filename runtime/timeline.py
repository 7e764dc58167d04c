"""Behavioural control: the state that commands change, and the timeline of commands.

`Dynamics` is everything that moves between commands — behaviour activations,
input channels, each action's tempo phase, the global filter blend — each a set
of Hermite channels (`transitions.Channels`), so the whole state at any later
time is a closed-form function of time until the next command.

`Timeline` holds the commands (scene events and live ones) in time order and
the state after each, computed lazily and cached; asking for frames anywhere
in time replays only what is needed. A live command invalidates only the cached
states after its own time.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Iterator, NamedTuple

import numpy as np

from .bounds import DRIVE_REARM
from .events import Event, Kind, spec
from .inhibition import Inhibitions
from .plan import Plan
from .transitions import Channels

DEFAULT_TEMPO_WARP = 1.0  # seconds for tempo matching to pull a phase onto the master clock
DEFAULT_FILTER_BLEND = 0.5  # seconds to blend a newly chosen global filter in or out


@dataclass(frozen=True, slots=True)
class Targets:
    """What the commands so far asked for (where each channel is heading, not where it is)."""

    behaviours: np.ndarray  # [B] each behaviour's selected level (0: released)
    inputs: np.ndarray  # [I] each input channel's value
    filter: int  # the global filter chosen, -1 none


class Segment(NamedTuple):
    """Frames `frames` of a block all see the same state: `state` (see Timeline.segments)."""

    frames: slice
    state: "Dynamics"


class Dynamics:
    """State of behaviours, inputs, tempo phases and filter blend after some command."""

    __slots__ = ("plan", "inh", "inp_chans", "lead", "act", "presence", "inp", "phase_err", "tempo", "cycles", "filt", "warp", "blend",
                 "drive_t0", "drive_v0", "drive_slope", "drive_armed")

    def __init__(self, plan: Plan, *, tempo_warp: float = DEFAULT_TEMPO_WARP, filter_blend: float = DEFAULT_FILTER_BLEND, initial_filter: int = -1):
        self.plan = plan
        B, A, F = plan.n_behaviours, plan.n_actions, len(plan.filter_names)
        self.warp, self.blend = float(tempo_warp), float(filter_blend)
        self.act = Channels(np.zeros(B), plan.behaviour_rise)
        # presence: 0 → 1 as a behaviour comes in, eased like its activation; it
        # says how much the behaviour's DOFs leave their rest pose (see compositor)
        self.presence = Channels(np.zeros(B), plan.behaviour_rise)
        # lead of each inhibition (runtime/inhibition.py): 1 for a one-way hold-down;
        # rivals start even and the one selected last takes the lead
        self.inh = Inhibitions.of(plan)
        self.lead = Channels(np.where(self.inh.rival, 0.5, 1.0), np.ones(len(self.inh)))
        self.inp = Channels(plan.input_default, plan.input_follow)
        # per input: its channel and every lagged copy of it (follow(x, T)), which its value sets
        inputs = np.arange(len(plan.input_names))
        self.inp_chans = tuple(((inputs == i) | (plan.input_source == i)).nonzero()[0] for i in inputs)
        # Phase of action a = tempo[a]·T + cycles[a] + phase_err(T): locked to the
        # master clock except while tempo matching pulls an error back to 0.
        self.phase_err = Channels(np.zeros(A), np.full(A, self.warp))
        self.tempo = plan.action_tempo.astype(np.float64).copy()
        self.cycles = np.zeros(A)
        initial = np.zeros(F)
        if initial_filter >= 0:
            initial[initial_filter] = 1.0
        self.filt = Channels(initial, np.full(F, self.blend))
        # drives: piecewise linear between events, v(t) = clip(v0 + slope·(t − t0), 0, 1)
        K = len(plan.drive_names)
        self.drive_t0 = np.zeros(K)
        self.drive_v0 = plan.drive_initial.astype(np.float64).copy()
        self.drive_slope = np.zeros(K)
        self.drive_armed = np.ones(K, dtype=bool)  # may fire when it reaches 1 (see next_urge)
        self._drive_slopes()

    def copy(self) -> "Dynamics":
        d = Dynamics.__new__(Dynamics)
        d.plan, d.warp, d.blend, d.inh, d.lead = self.plan, self.warp, self.blend, self.inh, self.lead.copy()
        d.inp_chans = self.inp_chans  # never changed
        d.act, d.presence, d.inp = self.act.copy(), self.presence.copy(), self.inp.copy()
        d.phase_err, d.filt = self.phase_err.copy(), self.filt.copy()
        d.tempo, d.cycles = self.tempo.copy(), self.cycles.copy()
        d.drive_t0, d.drive_v0, d.drive_slope = self.drive_t0.copy(), self.drive_v0.copy(), self.drive_slope.copy()
        d.drive_armed = self.drive_armed.copy()
        return d

    # ------------------------------------------------------------ commands
    def _move_behaviours(self, t: float, idx: np.ndarray, target: np.ndarray) -> None:
        if len(idx) == 0:
            return
        rise, fall = self.plan.behaviour_rise[idx], self.plan.behaviour_fall[idx]
        now = self.act.state(t, idx)
        self.act.retarget(t, idx, target, np.where(target > now[0], rise, fall), now=now)
        present = (target > 0.0).astype(np.float64)
        was = self.presence.target[idx]
        keep = self.presence.dur[idx]  # unchanged presence keeps its segment
        self.presence.retarget(t, idx, present, np.where(present > was, rise, np.where(present < was, fall, keep)))

    def apply(self, ev: Event) -> None:
        t = ev.time
        if len(self.drive_v0):
            if self.drive_t0[0] != t:  # (set together) a second event at one time (a Look's) finds them current
                self.drive_v0 = self.drives(np.array([t]))[0]
                self.drive_t0[:] = t
                # levels are linear between events, so their lowest since the last firing is at an event
                self.drive_armed |= self.drive_v0 < 1.0 - DRIVE_REARM
            if ev.derived:
                self.drive_armed[int(ev.b)] = False
        self._apply(ev)
        self._drive_slopes()

    def _apply(self, ev: Event) -> None:
        spec(ev.kind).apply(self, ev)  # runtime/events.py: what each kind does

    # what events do (runtime/events.py dispatches to these)
    def select(self, t: float, b: int, level: float) -> None:
        """Raise behaviour b to `level`; a group's others fall to 0; b takes the lead over its rivals."""
        plan = self.plan
        g = plan.behaviour_group[b]
        level = max(level, 0.0)
        if g >= 0:  # a group's behaviours exclude each other: b and its group's others move at once
            idx = ((plan.behaviour_group == g) | (np.arange(plan.n_behaviours) == b)).nonzero()[0]
            self._move_behaviours(t, idx, np.where(idx == b, level, 0.0))
        else:
            self._move_behaviours(t, np.array([b]), np.array([level]))
        lead, won = self.inh.leads_on_select(b)  # it takes the lead over its rivals
        if len(lead):
            self.lead.retarget(t, lead, won, plan.behaviour_rise[b])

    def release(self, t: float, b: int) -> None:
        self._move_behaviours(t, np.array([b]), np.zeros(1))

    def rest(self, t: float) -> None:
        n = self.plan.n_behaviours
        self._move_behaviours(t, np.arange(n), np.zeros(n))

    def set_input(self, t: float, i: int, value: float) -> None:
        # the input itself and every lagged copy of it (follow(x, T)) get the value
        chans = self.inp_chans[i]
        self.inp.retarget(t, chans, np.full(len(chans), value))

    def set_tempo(self, t: float, a: int, factor: float) -> None:
        """Action a's tempo becomes its declared tempo times `factor`."""
        self._set_tempo(t, a, self.plan.action_tempo[a] * factor)

    def set_filter(self, t: float, f: int) -> None:
        """Blend the global filter over to filter f (-1: none)."""
        target = np.zeros(len(self.plan.filter_names))
        if f >= 0:
            target[f] = 1.0
        self.filt.retarget(t, np.arange(len(target)), target)

    def _set_tempo(self, t: float, a: int, new: float) -> None:
        """Tempo change: the phase integrates on (no jump), its rate eases over, and
        tempo matching warps the phase onto the new master phase `new·T + k` for the
        nearest whole cycle k, over `warp` seconds."""
        if new == self.tempo[a]:
            return
        tt = np.array([t])
        err = self.phase_err.position(tt, [a])[0, 0]
        rate_err = self.phase_err.velocity(tt, [a])[0, 0]
        phase = self.tempo[a] * t + self.cycles[a] + err
        rate = self.tempo[a] + rate_err
        cycles = np.round(phase - new * t)
        self.tempo[a], self.cycles[a] = new, cycles
        ch = self.phase_err
        ch.t0[a], ch.p0[a], ch.v0[a], ch.target[a], ch.dur[a] = t, phase - new * t - cycles, rate - new, 0.0, self.warp

    # ------------------------------------------------------------ drives
    def _drive_slopes(self) -> None:
        """A drive is sated while any of its sating behaviours is selected (target > 0)."""
        if not len(self.drive_v0):
            return
        sated = self.plan.drive_sated @ (self.act.target > 0.0)  # boolean: any sating behaviour selected
        self.drive_slope = np.where(sated, -self.plan.drive_decay, self.plan.drive_rate)

    def drives(self, t: np.ndarray) -> np.ndarray:
        """Drive levels at times t → [N, K]."""
        v = self.drive_v0 + self.drive_slope * (t[:, None] - self.drive_t0)
        return np.minimum(np.maximum(v, 0.0, out=v), 1.0, out=v)

    def next_urge(self) -> Event | None:
        """The select a drive fires when it reaches 1, at the exact time it does.

        A drive that fired fires again only after its level has fallen below
        1 − DRIVE_REARM: one held at 1 (its urge does not sate it) would otherwise
        fire forever at one instant, and two drives taking turns in one group could
        fire ever faster. So a drive fires at most once per DRIVE_REARM / MAX_RATE
        seconds: the timeline's loop over events is bounded by construction.
        """
        rising = (self.drive_slope > 0.0) & self.drive_armed
        if not rising.any():
            return None
        when = np.where(rising, self.drive_t0 + (1.0 - self.drive_v0) / np.where(rising, self.drive_slope, 1.0), np.inf)
        k = int(np.argmin(when))
        # b carries the drive's index, so a plot can say who fired it
        return Event(float(when[k]), Kind.SELECT, int(self.plan.drive_urge[k]), float(self.plan.drive_level[k]), float(k), derived=True)

    # ------------------------------------------------------------ sampling
    def targets(self) -> Targets:
        """What the commands so far asked for (copies: the state stays unchanged)."""
        ft = self.filt.target
        chosen = int(np.argmax(ft)) if len(ft) and ft.max() > 0.5 else -1
        return Targets(self.act.target.copy(), self.inp.target.copy(), chosen)

    def activations(self, t: np.ndarray) -> np.ndarray:
        return np.maximum(self.act.position(t), 0.0)

    def leads(self, t: np.ndarray) -> np.ndarray:
        """Lead of each inhibition at times t → [N, J] (runtime/inhibition.py)."""
        return self.lead.position(t)

    def presences(self, t: np.ndarray) -> np.ndarray:
        p = self.presence.position(t)
        return np.minimum(np.maximum(p, 0.0, out=p), 1.0, out=p)

    def phases(self, t: np.ndarray, idx=slice(None)) -> np.ndarray:
        """Phase of actions idx at times t → [N, len(idx)]."""
        phase = self.tempo[idx] * t[:, None]
        phase += self.cycles[idx]
        err = self.phase_err
        if len(t) and np.any(err.t0[idx] + err.dur[idx] > t[0]):  # a tempo warp under way
            phase += err.position(t, idx)
        return phase  # settled errors are exactly 0: their target always is


class Timeline:
    """Commands in time order, with the state after each cached.

    Besides scheduled and live commands, drives fire events of their own: after
    each state the next crossing is known exactly, and it is inserted before the
    next command if it comes first. Such derived events are made lazily, in time
    order, and dropped (to be made again) when a live command lands before them.
    """

    def __init__(self, initial: Dynamics, events: list[Event] = ()):
        self._events: list[Event] = sorted(events, key=lambda e: e.time)  # stable: source order kept
        self._times: list[float] = [e.time for e in self._events]
        self._states: list[Dynamics] = [initial]  # _states[k]: after the first k events
        self._drives = len(initial.plan.drive_names) > 0
        self._urge: tuple[Dynamics, Event | None] | None = None  # (last state, its next_urge())

    @property
    def events(self) -> list[Event]:
        return list(self._events)

    def _advance(self, until: float = np.inf) -> bool:
        """Compute the next state; False when there is no event left at or before `until`."""
        n = len(self._states) - 1
        state = self._states[-1]
        upcoming = self._times[n] if n < len(self._events) else np.inf
        if self._drives:
            # asked on every materialize of the same last state: its urge once (states are not changed once made)
            if self._urge is None or self._urge[0] is not state:
                self._urge = (state, state.next_urge())
            urge = self._urge[1]
            if urge is not None and urge.time < upcoming:  # the drive fires first
                self._events.insert(n, urge)
                self._times.insert(n, urge.time)
                upcoming = urge.time
        if upcoming > until or n >= len(self._events):
            return False
        s = state.copy()
        s.apply(self._events[n])
        self._states.append(s)
        # Events at the same time (a Look's two inputs) go into one state: no frame sees
        # the one between them, and a drive's next firing from it cannot come earlier.
        while n + 1 < len(self._events) and self._times[n + 1] == self._times[n]:
            n += 1
            s.apply(self._events[n])
            self._states.append(s)
        return True

    def _materialize(self, until: float) -> None:
        """Every event (derived ones included) at or before `until` exists."""
        while self._advance(until):
            pass

    def materialize_staged(self, t: np.ndarray, before: float | None = None) -> Iterator[None]:
        """What `segments(t, before)` makes first (the states of the events up to then), a
        state a stage (runtime/staged.py): after a command each is ~0.1-0.2 ms."""
        if len(t):
            until = float(t[-1]) if before is None else min(float(t[-1]), before)
            while self._advance(until):
                yield

    def state_after(self, k: int) -> Dynamics:
        while len(self._states) <= k:
            if not self._advance():
                break
        return self._states[min(k, len(self._states) - 1)]

    def state_at(self, t: float) -> Dynamics:
        self._materialize(t)
        return self.state_after(bisect.bisect_right(self._times, t))

    def insert(self, ev: Event) -> None:
        """A live command: placed after every event at or before its time."""
        k = bisect.bisect_right(self._times, ev.time)
        # a drive's later firings depended on the state this command changes
        keep = [i for i in range(k, len(self._events)) if not self._events[i].derived]
        self._events = self._events[:k] + [ev] + [self._events[i] for i in keep]
        self._times[k:] = [e.time for e in self._events[k:]]
        del self._states[k + 1 :]

    def targets_at(self, t: float) -> Targets:
        """What the commands at or before t asked for (the preview's buttons and pads)."""
        return self.state_at(t).targets()

    def segments(self, t: np.ndarray, before: float | None = None) -> Iterator[Segment]:
        """Yield Segment(frames, state) covering the sorted times t: each frame sees every
        event at or before its own time.

        With `before`, the *present state extrapolated*: only events earlier than
        `before` count, so frames from then on follow the state as it is at `before`
        (the filter's causal look-ahead never sees a scheduled or derived future event)."""
        if len(t) == 0:
            return
        for _ in self.materialize_staged(t, before):
            pass
        times = self._times
        last = len(times) if before is None else bisect.bisect_left(times, before)
        first, end = bisect.bisect_right(times, float(t[0])), bisect.bisect_right(times, float(t[-1]))
        if min(first, last) == min(end, last):  # one state for the whole block (t is sorted): the common case
            yield Segment(slice(0, len(t)), self.state_after(min(first, last)))
            return
        k = np.searchsorted(np.asarray(times), t, side="right") if times else np.zeros(len(t), dtype=np.intp)
        if before is not None:
            k = np.minimum(k, last)
        cuts = np.flatnonzero(np.diff(k)) + 1
        bounds = np.concatenate([[0], cuts, [len(t)]])
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            yield Segment(slice(int(lo), int(hi)), self.state_after(int(k[lo])))

    def first_event_from(self, t: float) -> float:
        """The time of the first event (scheduled, live or derived) at or after t; inf if none."""
        self._materialize(t)  # also makes the next derived event, if it comes first
        k = bisect.bisect_left(self._times, t)
        return self._times[k] if k < len(self._times) else np.inf

    def forget_before(self, t: float) -> None:
        """Drop what no frame at or after t can need (a puppet sends a command every
        frame; an hour of them must not pile up)."""
        k = min(bisect.bisect_right(self._times, t), len(self._states) - 1)
        if k <= 1:
            return
        base = self._states[k]
        self._events = self._events[k:]
        self._times = self._times[k:]
        self._states = [base] + self._states[k + 1 :]

