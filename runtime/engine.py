"""The runtime: a Plan in, frames of DOF targets out — stepwise or in batch.

Both modes run the same code: frames are computed in blocks by evaluating the
closed-form state (see `timeline.py`) at the frame times ``i / rate``. Stepwise
mode computes a block ahead and serves it frame by frame (the paper's "compute
ahead"; a live command drops what was computed ahead of it), batch mode asks
for all frames at once. Because every value is a function of time alone, a 30
Hz and a 1 kHz run agree at their common times, and stepwise equals batch.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from animotion.diagnostics import CommandError

from . import commands as C
from .compositor import Compositor, Frames
from .plan import EV_FILTER, EV_RELEASE, EV_REST, EV_SELECT, EV_SET, EV_TEMPO, Plan
from .programs import Programs
from .timeline import DEFAULT_TEMPO_WARP, Dynamics, Event, Timeline

CHUNK = 16384  # frames per batch block: big enough for numpy, small enough for memory


def frame_count(duration: float, rate: float) -> int:
    """Frames in [0, duration): t = i / rate for i < duration · rate."""
    return max(0, int(np.floor(duration * rate + 1e-9)))


def scene_events(plan: Plan, scene: str | None, behaviour: str | None) -> list[Event]:
    if scene is not None and behaviour is not None:
        raise CommandError("choose a scene or a behaviour, not both")
    if scene is not None:
        s = _lookup(plan, "scene", scene)
        sl = plan.scene_events(s)
        return [
            Event(float(plan.ev_time[e]), int(plan.ev_kind[e]), int(plan.ev_target[e]), float(plan.ev_a[e]), float(plan.ev_b[e]))
            for e in range(sl.start, sl.stop)
        ]
    if behaviour is not None:
        return [Event(0.0, EV_SELECT, _lookup(plan, "behaviour", behaviour), 1.0)]
    return []


def _lookup(plan: Plan, table: str, name: str) -> int:
    try:
        return plan.index(table, name)
    except KeyError:
        import difflib

        names = getattr(plan, f"{table}_names")
        close = difflib.get_close_matches(name, names, n=1) or [n for n in names if n.lower() == name.lower()]
        hint = f"; did you mean {close[0]!r}?" if close else (f" (it has: {', '.join(names)})" if names else "")
        raise CommandError(f"the program has no {table} named {name!r}{hint}") from None


@dataclass
class Render:
    times: np.ndarray  # [N] = i / rate
    values: np.ndarray  # [N, D] DOF targets (normalized, after compositor and filterbank)
    activations: np.ndarray | None  # [N, B] effective behaviour activations
    dof_names: list[str] = field(default_factory=list)
    behaviour_names: list[str] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)


class Runtime:
    """One running program. `step()` gives the next frame; `command()` steers it."""

    def __init__(
        self,
        plan: Plan,
        *,
        rate: float = 30.0,
        seed: int = 0,
        scene: str | None = None,
        behaviour: str | None = None,
        filter: str | None = None,
        tempo_warp: float = DEFAULT_TEMPO_WARP,
        block: int | None = None,
    ):
        if not rate > 0:
            raise CommandError(f"the frame rate must be positive, not {rate}")
        self.plan, self.rate, self.seed = plan, float(rate), int(seed)
        self.period = 1.0 / self.rate
        self.programs = Programs(plan, self.seed)
        self.compositor = Compositor(plan, self.programs)
        initial_filter = _lookup(plan, "filter", filter) if filter is not None else -1
        events = scene_events(plan, scene, behaviour)
        self.timeline = Timeline(Dynamics(plan, tempo_warp=tempo_warp, initial_filter=initial_filter), events)
        self.scene_end = max((e.time for e in events), default=0.0)
        self.filtering = len(plan.filter_names) > 0
        # frames computed ahead per refill: small enough that a refill fits inside one
        # frame period even at 1 kHz, large enough to amortize numpy call overhead
        self.block = int(block or 64)
        self.frame = 0  # index of the next frame step() returns
        self.time = 0.0  # time of the last frame returned
        self._cache: tuple[int, int, Frames] | None = None  # frames served to the filter stream
        self._block_start, self._block_x = 0, None  # frames computed ahead (unfiltered plans)
        self._stream = None
        self._bank = None
        if self.filtering:
            from .filterbank import FilterBank, FilterStream

            self._bank = FilterBank(self.rate)
            self._stream = FilterStream(
                self._bank, self._source_x, self._source_gains, mask=plan.dof_filtered.astype(bool)
            )

    # ------------------------------------------------------------ computing frames
    def compute(self, start: int, stop: int, out: np.ndarray | None = None) -> Frames:
        """Unfiltered frames start..stop-1 (DOF targets written into `out` if given)."""
        t = np.arange(start, stop, dtype=np.float64) / self.rate
        D, B = self.plan.n_dofs, self.plan.n_behaviours
        x = np.empty((len(t), D)) if out is None else out
        act = np.empty((len(t), B))
        gains = np.empty((len(t), 8)) if self.filtering else None
        for sl, dyn in self.timeline.segments(t):
            fr = self.compositor.frames(dyn, t[sl], self.filtering)
            x[sl], act[sl] = fr.x, fr.activations
            if gains is not None:
                gains[sl] = fr.gains
        return Frames(x, act, gains)

    def _cached(self, start: int, stop: int) -> Frames:
        """Frames for the filter stream, which asks in small blocks: compute at least
        `self.block` frames at a time and serve slices (valid until a command)."""
        c = self._cache
        if c is None or not (c[0] <= start and stop <= c[1]):
            span = max(stop - start, self.block)
            c = self._cache = (start, start + span, self.compute(start, start + span))
        i, j = start - c[0], stop - c[0]
        fr = c[2]
        return Frames(fr.x[i:j], fr.activations[i:j], None if fr.gains is None else fr.gains[i:j])

    def _source_x(self, start: int, stop: int) -> np.ndarray:
        return self._cached(start, stop).x

    def _source_gains(self, start: int, stop: int) -> np.ndarray:
        return self._cached(start, stop).gains

    # ------------------------------------------------------------ stepwise
    def step(self, dt: float | None = None) -> np.ndarray:
        """The next frame (DOF targets, float64[D]); frames lie on the grid i / rate."""
        if dt is not None and abs(dt - self.period) > 1e-9 * self.period:
            raise ValueError(f"this runtime steps at {self.rate:g} Hz (dt = {self.period:g} s); make one with rate = 1 / dt")
        n = self.frame
        if self._stream is not None:
            y = self._stream.next()
        else:
            if self._block_x is None or not (self._block_start <= n < self._block_start + len(self._block_x)):
                self._block_start, self._block_x = n, self.compute(n, n + self.block).x
            y = self._block_x[n - self._block_start]
        self.time = n / self.rate
        self.frame = n + 1
        if n % 4096 == 4095:  # keep a long puppet session's command history bounded
            keep = (self._bank.history if self._bank is not None else 0) / self.rate + 1.0
            self.timeline.forget_before(self.time - keep)
        return np.array(y, dtype=np.float64)

    def command(self, cmd: C.Command) -> None:
        """Apply a command now (at the time of the last frame returned)."""
        self.command_at(cmd, self.time)

    def command_at(self, cmd: C.Command, time: float) -> None:
        """Apply a command that takes effect at `time` (seconds on this runtime's clock,
        past or future): a lockstep show's commands carry the show time they act at."""
        events = self._resolve(cmd, float(time))
        if self._stream is not None:
            self._stream.invalidate(self.frame)  # before the source changes
        for ev in events:
            self.timeline.insert(ev)
        self._cache = None
        self._block_x = None

    def _resolve(self, cmd: C.Command, t: float) -> list[Event]:
        plan = self.plan
        if isinstance(cmd, C.Select):
            return [Event(t, EV_SELECT, _lookup(plan, "behaviour", cmd.behaviour), float(cmd.level))]
        if isinstance(cmd, C.Release):
            return [Event(t, EV_RELEASE, _lookup(plan, "behaviour", cmd.behaviour))]
        if isinstance(cmd, C.SetInput):
            return [Event(t, EV_SET, _lookup(plan, "input", cmd.name), float(cmd.value))]
        if isinstance(cmd, C.Look):
            return [Event(t, EV_SET, plan.index("input", "gaze.x"), float(cmd.x)), Event(t, EV_SET, plan.index("input", "gaze.y"), float(cmd.y))]
        if isinstance(cmd, (C.Drive, C.Stop)):
            f, tr = (cmd.forward, cmd.turn) if isinstance(cmd, C.Drive) else (0.0, 0.0)
            return [
                Event(t, EV_SET, plan.index("input", "drive.forward"), float(f)),
                Event(t, EV_SET, plan.index("input", "drive.turn"), float(tr)),
            ]
        if isinstance(cmd, C.Tempo):
            if not cmd.value > 0:
                raise CommandError(f"tempo must be positive, not {cmd.value}")
            return [Event(t, EV_TEMPO, _lookup(plan, "action", cmd.action), float(cmd.value))]
        if isinstance(cmd, C.Rest):
            return [Event(t, EV_REST)]
        if isinstance(cmd, C.SetFilter):
            return [Event(t, EV_FILTER, _lookup(plan, "filter", cmd.name) if cmd.name else -1)]
        raise CommandError(f"not a runtime command: {cmd!r}")

    # ------------------------------------------------------------ inspection
    def activations(self) -> np.ndarray:
        """Effective behaviour activations at the last frame returned."""
        t = np.array([self.time])
        return self.compositor.effective(self.timeline.state_at(self.time).activations(t))[0]

    def drives(self) -> dict[str, float]:
        """Each drive's level at the last frame returned."""
        levels = self.timeline.state_at(self.time).drives(np.array([self.time]))[0]
        return dict(zip(self.plan.drive_names, levels.tolist()))

    def current_behaviours(self, threshold: float = 0.05) -> list[str]:
        act = self.activations()
        order = np.argsort(-act, kind="stable")
        return [self.plan.behaviour_names[b] for b in order if act[b] > threshold]

    @property
    def done(self) -> bool:
        """A scene has played out: its last event is past and everything has settled."""
        settle = float(np.max(np.concatenate([self.plan.behaviour_rise, self.plan.behaviour_fall, [0.0]])))
        return self.time >= self.scene_end + settle + 1.0

    # ------------------------------------------------------------ batch
    def render_frames(self, n: int, *, with_activations: bool = True, progress: Callable[[int, int], None] | None = None) -> Render:
        """Frames 0..n-1 in one go (equal to n calls of step(), within 1e-9)."""
        plan = self.plan
        ahead = self._bank.lookahead if self._bank is not None else 0
        total = n + ahead
        x = np.empty((total, plan.n_dofs))
        act = np.empty((n, plan.n_behaviours)) if with_activations else None
        gains = np.empty((n, 8)) if self.filtering else None
        for start in range(0, total, CHUNK):
            stop = min(total, start + CHUNK)
            fr = self.compute(start, stop, out=x[start:stop])
            keep = max(0, min(stop, n) - start)
            if keep:
                if act is not None:
                    act[start : start + keep] = fr.activations[:keep]
                if gains is not None:
                    gains[start : start + keep] = fr.gains[:keep]
            if progress is not None:
                progress(min(stop, n), n)
        self._cache = None
        if self._bank is not None:
            mask = plan.dof_filtered.astype(bool)
            values = x[:n].copy()
            if mask.any():
                values[:, mask] = self._bank.apply_future(x[:, mask], gains)
        else:
            values = x[:n]
        times = np.arange(n, dtype=np.float64) / self.rate
        events = [(e.time, _describe(plan, e)) for e in self.timeline.events if e.time < n / self.rate]
        return Render(times, values, act, list(plan.dof_names), list(plan.behaviour_names), events)


def _describe(plan: Plan, e: Event) -> str:
    """A scene event as a plot label: `HAPPY`, `SLEEPY 0.5`, `gaze.x = 0.2`."""
    if e.kind == EV_SELECT:
        name = plan.behaviour_names[e.target]
        label = name if e.a == 1.0 else f"{name} {e.a:g}"
        return f"{label} (drive {plan.drive_names[int(e.b)]})" if e.derived else label
    if e.kind == EV_RELEASE:
        return f"release {plan.behaviour_names[e.target]}"
    if e.kind == EV_SET:
        return f"{plan.input_names[e.target]} = {e.a:g}"
    if e.kind == EV_TEMPO:
        return f"tempo {plan.action_names[e.target]} {e.a:g}"
    if e.kind == EV_FILTER:
        return f"filter {plan.filter_names[e.target] if e.target >= 0 else 'none'}"
    return "rest"


def render(
    plan: Plan,
    *,
    duration: float,
    rate: float,
    scene: str | None = None,
    behaviour: str | None = None,
    seed: int = 0,
    filter: str | None = None,
    tempo_warp: float = DEFAULT_TEMPO_WARP,
    with_activations: bool = True,
    progress: Callable[[int, int], None] | None = None,
) -> Render:
    """Render `duration` seconds at `rate` Hz: deterministic for (plan, scene, seed, rate, duration)."""
    rt = Runtime(plan, rate=rate, seed=seed, scene=scene, behaviour=behaviour, filter=filter, tempo_warp=tempo_warp)
    return rt.render_frames(frame_count(duration, rate), with_activations=with_activations, progress=progress)
