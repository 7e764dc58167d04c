"""The Plan: everything the runtime needs, as plain data (numpy arrays + names).

The compiler produces a Plan; the runtime consumes it. A Plan saves to one
``.plan`` file (a numpy ``.npz`` archive holding the arrays and a JSON header)
and loads without the parser, so a robot's computer can run a compiled program
with only numpy/scipy/pyserial installed.

Indices: D DOFs, I input channels, K noise tables, P programs, G triggers,
A actions, B behaviours, F filters, S scenes, E scene events.
"""
from __future__ import annotations

import io
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path

import numpy as np

from animotion.diagnostics import PlanError
from animotion.files import write_atomic

from .commands import BUILTIN_INPUTS, BUILTIN_RANGES  # noqa: F401 - the plan's built-in inputs
from .events import NAMES as EVENT_NAMES
from .events import Kind, describe
from .ops import OP_INDEX, OPS

PLAN_FORMAT = 2  # 2: drives

ABSOLUTE, RELATIVE = 0, 1
KIND_NAMES = ("absolute", "relative")

# Scene / puppet event kinds (runtime/events.py): `look`, `drive` and `stop` become
# `set` events on the built-in inputs gaze.* and drive.* (runtime/commands.py). A
# `curve` event (ev_a = a keyframed curve's index) makes an input's target follow
# that curve from its time; a Runtime turns it into `set` events on its frame grid.
EVENT_KINDS = EVENT_NAMES
EV_SELECT, EV_RELEASE, EV_SET, EV_TEMPO, EV_REST, EV_FILTER, EV_CURVE = Kind

N_BANDS = 7  # filter gains: bands 0 (highest) .. 6, then the DC / residual gain


def _f(*shape):
    return field(default_factory=lambda: np.zeros(shape, dtype=np.float64))


def _i(*shape, fill=0):
    return field(default_factory=lambda: np.full(shape, fill, dtype=np.int32))


# A dataclass for `fields` (the file format is its fields), without the methods the decorator
# writes as source and compiles at every start (~4 ms of a lint, for 64 fields): __init__ is
# one loop over the fields (keywords only, as every caller passes them); equality by value
# means little for a Plan (`==` of its arrays is ambiguous: numpy raises) and its fields'
# repr is pages long. The docstring spares the decorator writing one from the signature.
@dataclass(init=False, eq=False, repr=False)
class Plan:
    """A compiled program: its tables, by the names and indices of the module docstring."""

    robot: str = ""
    sources: list[str] = field(default_factory=list)

    # DOF table
    dof_names: list[str] = field(default_factory=list)
    dof_kind: np.ndarray = _i(0)  # ABSOLUTE | RELATIVE
    dof_rest: np.ndarray = _f(0)
    dof_lo: np.ndarray = _f(0)  # limits in normalized units ([0,1] / [-1,1] by default)
    dof_hi: np.ndarray = _f(0)
    dof_filtered: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    # live inputs; input_source[i] = j >= 0 makes channel i a lagged copy of j
    input_names: list[str] = field(default_factory=list)
    input_default: np.ndarray = _f(0)
    input_follow: np.ndarray = _f(0)
    input_source: np.ndarray = _i(0)

    # noise tables
    noise_names: list[str] = field(default_factory=list)
    noise_seed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    # programs: instructions (op, dst, a, b, c); program p is
    # code[prog_start[p] : prog_start[p] + prog_len[p]], result in register prog_out[p]
    code: np.ndarray = field(default_factory=lambda: np.zeros((0, 5), dtype=np.int32))
    consts: np.ndarray = _f(0)
    prog_start: np.ndarray = _i(0)
    prog_len: np.ndarray = _i(0)
    prog_nreg: np.ndarray = _i(0)
    prog_out: np.ndarray = _i(0)
    prog_text: list[str] = field(default_factory=list)  # the source expression, for dumps

    # triggers (random-triggered shapes); the shape is a program of u in [0, 1)
    trig_rate: np.ndarray = _f(0)  # events per second of local time
    trig_gap: np.ndarray = _f(0)  # refractory seconds after an event ends
    trig_length: np.ndarray = _f(0)  # seconds an event lasts
    trig_shape: np.ndarray = _i(0)
    trig_seed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    # keyframed curves (runtime/keyframes.py): curve k has knots key_time[s : s + n] and
    # cubics key_coef[s : s + n] for s = key_start[k], n = key_len[k]; key_period 0: one-shot
    key_start: np.ndarray = _i(0)
    key_len: np.ndarray = _i(0)
    key_period: np.ndarray = _f(0)
    key_time: np.ndarray = _f(0)
    key_coef: np.ndarray = _f(0, 4)

    # actions: per (action, dof) the LOW, HIGH and FUNCTION programs (-1 if unmasked)
    action_names: list[str] = field(default_factory=list)
    action_tempo: np.ndarray = _f(0)
    action_mask: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))
    action_low: np.ndarray = _i(0, 0)
    action_high: np.ndarray = _i(0, 0)
    action_func: np.ndarray = _i(0, 0)

    # behaviours: weighted sets of actions
    behaviour_names: list[str] = field(default_factory=list)
    behaviour_weights: np.ndarray = _f(0, 0)  # [B, A]
    behaviour_group: np.ndarray = _i(0)  # -1: ungrouped (layers on top)
    group_names: list[str] = field(default_factory=list)
    behaviour_rise: np.ndarray = _f(0)  # seconds to reach a raised target
    behaviour_fall: np.ndarray = _f(0)  # seconds to reach a lowered target
    behaviour_filter: np.ndarray = _i(0)  # filter blended in with activation, -1 none
    inhibit: np.ndarray = _f(0, 0)  # [B, B]: inhibit[a, b] = k, a's activation holds b down
    idle_behaviour: int = -1  # the robot's `idle` behaviour (live sessions start in it), -1 none

    # drives (feedback): accumulators in [0, 1] that grow at `rate` while none of their
    # sating behaviours is selected, fall at `decay` while one is, and select `urge`
    # (at `level`) when they reach 1
    drive_names: list[str] = field(default_factory=list)
    drive_rate: np.ndarray = _f(0)  # per second
    drive_decay: np.ndarray = _f(0)  # per second
    drive_urge: np.ndarray = _i(0)  # behaviour index
    drive_level: np.ndarray = _f(0)
    drive_initial: np.ndarray = _f(0)
    drive_sated: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), dtype=bool))  # [K, B]

    # filters: gains of bands 0..6 and DC
    filter_names: list[str] = field(default_factory=list)
    filter_gains: np.ndarray = _f(0, N_BANDS + 1)

    # scenes: events sorted by (scene, time, source order)
    scene_names: list[str] = field(default_factory=list)
    scene_duration: np.ndarray = _f(0)  # time of the last event (a render may run longer)
    ev_scene: np.ndarray = _i(0)
    ev_time: np.ndarray = _f(0)
    ev_kind: np.ndarray = _i(0)
    ev_target: np.ndarray = _i(0)  # behaviour / input / action / filter index, -1 none
    ev_a: np.ndarray = _f(0)  # level / value / tempo
    ev_b: np.ndarray = _f(0)

    op_names: list[str] = field(default_factory=lambda: [op.name for op in OPS])

    def __init__(self, **values: object) -> None:
        for f in _FIELDS:
            if f.name in values:
                value = values.pop(f.name)
            elif f.default_factory is not MISSING:
                value = f.default_factory()
            else:
                value = f.default
            setattr(self, f.name, value)
        if values:
            raise TypeError(f"Plan has no field {sorted(values)[0]!r}")

    def __repr__(self) -> str:
        return (f"<Plan {self.robot!r}: {self.n_dofs} DOFs, {len(self.code)} instructions, {self.n_actions} actions,"
                f" {self.n_behaviours} behaviours, {len(self.scene_names)} scenes>")

    # ------------------------------------------------------------ sizes & lookups
    @property
    def n_dofs(self) -> int:
        return len(self.dof_names)

    @property
    def n_actions(self) -> int:
        return len(self.action_names)

    @property
    def n_behaviours(self) -> int:
        return len(self.behaviour_names)

    def index(self, table: str, name: str) -> int:
        """Index of `name` in one of the name tables (dof, input, action, behaviour, filter, scene)."""
        names = getattr(self, f"{table}_names")
        try:
            return names.index(name)
        except ValueError:
            raise KeyError(f"no {table} named {name!r}") from None

    def program(self, p: int) -> np.ndarray:
        s = int(self.prog_start[p])
        return self.code[s : s + int(self.prog_len[p])]

    def curve(self, k: int) -> tuple[np.ndarray, np.ndarray, float]:
        """Keyframed curve k as (knots, coef, period), for keyframes.evaluate."""
        s, n = int(self.key_start[k]), int(self.key_len[k])
        return self.key_time[s : s + n], self.key_coef[s : s + n], float(self.key_period[k])

    def scene_events(self, s: int) -> slice:
        idx = np.flatnonzero(self.ev_scene == s)
        return slice(int(idx[0]), int(idx[-1]) + 1) if len(idx) else slice(0, 0)

    # ------------------------------------------------------------ persistence
    def save(self, path: str | Path) -> None:
        arrays, meta = {}, {"format": PLAN_FORMAT}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                arrays[f.name] = v
            else:
                meta[f.name] = v
        import json  # here: a lint lowers to a Plan, and never writes one

        arrays["__meta__"] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        write_atomic(path, buf.getvalue())

    @staticmethod
    def load(path: str | Path) -> "Plan":
        """Read and check a plan file: PlanError for anything a valid plan cannot hold
        (runtime/plan_check.py), so a loaded plan is safe to run."""
        from .plan_check import build_plan, read_archive  # here: a lint lowers to a Plan, and never reads one

        meta, arrays = read_archive(path)
        version = meta.pop("format", None)
        if version != PLAN_FORMAT:
            raise PlanError(f"{path}: plan format {version}, this animotion reads format {PLAN_FORMAT}; recompile it")
        return build_plan(meta, arrays, path)

    def _remap_ops(self) -> None:
        """Map the opcodes of the file's op table onto this build's."""
        if list(self.op_names) == [op.name for op in OPS] or len(self.code) == 0:
            return
        try:
            table = np.array([OP_INDEX[n] for n in self.op_names], dtype=np.int32)
        except KeyError as e:
            raise PlanError(f"plan uses operation {e.args[0]!r}, unknown to this animotion") from None
        self.code = self.code.copy()
        self.code[:, 0] = table[self.code[:, 0]]
        self.op_names = [op.name for op in OPS]

    # ------------------------------------------------------------ dump
    def disassemble(self, p: int) -> list[str]:
        lines = []
        for op, dst, a, b, c in self.program(p):
            spec = OPS[op]
            if spec.kind == "const":
                args = repr(float(self.consts[a]))
            elif spec.kind == "time":
                args = ""
            elif spec.kind == "input":
                args = self.input_names[a]
            elif spec.name == "noise":
                args = f"{self.noise_names[a]} r{b}"
            elif spec.name == "trigger":
                args = f"#{a} r{b}"
            elif spec.name == "keys":
                args = f"k{a} r{b}"
            elif spec.kind == "unary":
                args = f"r{a}"
            elif spec.kind == "binary":
                args = f"r{a} r{b}"
            else:
                args = f"r{a} r{b} r{c}"
            lines.append(f"r{dst} = {spec.name} {args}".rstrip())
        return lines

    def dump(self) -> str:
        """A readable listing of the plan (golden-tested: keep it stable)."""
        out = [f"plan format {PLAN_FORMAT}  robot {self.robot}"]
        out.append(f"dofs {self.n_dofs}")
        for d, name in enumerate(self.dof_names):
            out.append(
                f"  {d:3d} {name:<16} {KIND_NAMES[self.dof_kind[d]]:<8} rest {self.dof_rest[d]:g}"
                f" range [{self.dof_lo[d]:g}, {self.dof_hi[d]:g}]" + ("" if self.dof_filtered[d] else " unfiltered")
            )
        out.append(f"inputs {len(self.input_names)}")
        for i, name in enumerate(self.input_names):
            src = f" follows {self.input_names[self.input_source[i]]}" if self.input_source[i] >= 0 else ""
            out.append(f"  {i:3d} {name:<16} default {self.input_default[i]:g} follow {self.input_follow[i]:g} s{src}")
        out.append(f"noise {len(self.noise_names)}")
        for k, name in enumerate(self.noise_names):
            out.append(f"  {k:3d} {name:<16} seed {self.noise_seed[k]}")
        out.append(f"programs {len(self.prog_start)}")
        for p in range(len(self.prog_start)):
            out.append(f"  p{p}: {self.prog_text[p] if p < len(self.prog_text) else ''}  -> r{self.prog_out[p]}")
            out.extend("      " + line for line in self.disassemble(p))
        out.append(f"triggers {len(self.trig_rate)}")
        for g in range(len(self.trig_rate)):
            out.append(
                f"  #{g} shape p{self.trig_shape[g]} rate {self.trig_rate[g]:g} /s gap {self.trig_gap[g]:g} s"
                f" length {self.trig_length[g]:g} s seed {self.trig_seed[g]}"
            )
        if len(self.key_start):  # (absent from plans without curves: their dumps stay as they were)
            out.append(f"curves {len(self.key_start)}")
            for k in range(len(self.key_start)):
                knots, coef, period = self.curve(k)
                keys = ", ".join(f"{t:g}: {c[3]:g}" for t, c in zip(knots, coef))
                out.append(f"  k{k} keys({keys}" + (f") loop {period:g} s" if period else ")"))
        out.append(f"actions {self.n_actions}")
        for a, name in enumerate(self.action_names):
            out.append(f"  {a:3d} {name}  tempo {self.action_tempo[a]:g}")
            for d in np.flatnonzero(self.action_mask[a]):
                out.append(
                    f"        {self.dof_names[d]:<16} low p{self.action_low[a, d]}"
                    f" high p{self.action_high[a, d]} f p{self.action_func[a, d]}"
                )
        out.append(f"behaviours {self.n_behaviours}")
        for b, name in enumerate(self.behaviour_names):
            g = self.behaviour_group[b]
            flt = self.behaviour_filter[b]
            out.append(
                f"  {b:3d} {name}  group {self.group_names[g] if g >= 0 else '-'}"
                f" rise {self.behaviour_rise[b]:g} s fall {self.behaviour_fall[b]:g} s"
                + (f" filter {self.filter_names[flt]}" if flt >= 0 else "")
            )
            for a in np.flatnonzero(self.behaviour_weights[b]):
                out.append(f"        [{self.action_names[a]}, {self.behaviour_weights[b, a]:g}]")
        out.append(f"idle {self.behaviour_names[self.idle_behaviour] if self.idle_behaviour >= 0 else '-'}")
        rows, cols = np.nonzero(self.inhibit)
        out.append(f"inhibitions {len(rows)}")
        for a, b in zip(rows, cols):
            out.append(f"  {self.behaviour_names[a]} -> {self.behaviour_names[b]} {self.inhibit[a, b]:g}")
        out.append(f"drives {len(self.drive_names)}")
        for k, name in enumerate(self.drive_names):
            sated = ", ".join(self.behaviour_names[b] for b in np.flatnonzero(self.drive_sated[k]))
            out.append(
                f"  {name}  rate {self.drive_rate[k]:g} /s decay {self.drive_decay[k]:g} /s start {self.drive_initial[k]:g}"
                f" urge {self.behaviour_names[self.drive_urge[k]]} {self.drive_level[k]:g} sated by {sated}"
            )
        out.append(f"filters {len(self.filter_names)}")
        for f_, name in enumerate(self.filter_names):
            out.append(f"  {name:<16} gains " + " ".join(f"{g:g}" for g in self.filter_gains[f_]))
        out.append(f"scenes {len(self.scene_names)}")
        for s, name in enumerate(self.scene_names):
            out.append(f"  {name}  ({self.scene_duration[s]:g} s)")
            for e in range(*self.scene_events(s).indices(len(self.ev_time))):
                out.append("      " + self.describe_event(e))
        return "\n".join(out) + "\n"

    def describe_event(self, e: int) -> str:
        what = describe(self, int(self.ev_kind[e]), int(self.ev_target[e]), float(self.ev_a[e]))
        return f"at {self.ev_time[e]:g} s {what}"


_FIELDS = fields(Plan)  # what Plan.__init__ sets, in order
