"""A plan file is untrusted input: read it within bounded sizes, and check everything it holds.

`read_archive` reads the `.npz` archive without trusting its headers: every
member is read with a byte budget (a zip bomb stops at the budget, whatever
its headers claim) and every array's header is checked against its bytes
before an array is made. `check_plan` then checks what the runtime relies on:
shapes and dtypes, every index, finiteness, and every bound of
`runtime/bounds.py`. Both raise PlanError saying what is wrong, so a tampered
or corrupt plan can only be refused, never crash, hang or reach a motor.
"""
from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import MISSING, fields
from pathlib import Path

import numpy as np

from animotion.diagnostics import PlanError

from . import bounds
from .ops import OP_INDEX, OPS

_KINDS_FOR = {"b": "b", "i": "iu", "f": "fiu"}  # the dtype kinds a field of each kind accepts


def read_archive(path: str | Path) -> tuple[dict, dict[str, np.ndarray]]:
    """(meta, arrays) of a plan file, read within MAX_PLAN_BYTES."""
    try:
        size = os.path.getsize(path)
    except OSError as e:
        raise PlanError(f"{path}: cannot read the plan ({e.strerror or e})") from None
    if size > bounds.MAX_PLAN_BYTES:
        raise PlanError(f"{path}: {size} bytes, larger than a plan may be ({bounds.MAX_PLAN_BYTES})")
    import zipfile  # here, not at the top: the compiler imports this module (~6 ms: zipfile, shutil), reads no plan

    archive_errors = (OSError, EOFError, ValueError, KeyError, NotImplementedError, RuntimeError, struct.error,
                      zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error)
    arrays: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            if len(infos) > bounds.MAX_PLAN_MEMBERS:
                raise PlanError(f"{path}: {len(infos)} members, more than a plan has")
            budget = bounds.MAX_PLAN_BYTES
            for info in infos:
                if not info.filename.endswith(".npy"):
                    raise PlanError(f"{path}: not an animotion plan (member {info.filename[:40]!r})")
                if info.file_size <= budget:
                    with zf.open(info) as f:
                        data = f.read(budget + 1)  # bounded whatever the header says
                if info.file_size > budget or len(data) > budget:
                    raise PlanError(f"{path}: expands to more than {bounds.MAX_PLAN_BYTES} bytes")
                budget -= len(data)
                arrays[info.filename[:-4]] = _npy(data, info.filename)
    except PlanError:
        raise
    except archive_errors as e:
        raise PlanError(f"{path}: not a readable animotion plan ({type(e).__name__}: {e})") from None
    raw = arrays.pop("__meta__", None)
    if raw is None or raw.dtype != np.uint8 or raw.ndim != 1:
        raise PlanError(f"{path}: not an animotion plan")
    import json  # here: a lint lowers to a Plan, and never reads one

    try:
        meta = json.loads(raw.tobytes().decode("utf-8"))
    except (ValueError, RecursionError) as e:
        raise PlanError(f"{path}: not a readable animotion plan (its header: {type(e).__name__})") from None
    if not isinstance(meta, dict):
        raise PlanError(f"{path}: not an animotion plan (its header is not an object)")
    return meta, arrays


def _npy(data: bytes, name: str) -> np.ndarray:
    """One `.npy` member → array: plain bool/int/float dtypes only, and exactly the bytes the header says."""
    buf = io.BytesIO(data)
    major, _ = np.lib.format.read_magic(buf)
    if major == 1:
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(buf)
    elif major in (2, 3):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(buf)
    else:
        raise ValueError(f"{name}: npy version {major}")
    if dtype.kind not in "biuf" or dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
        raise ValueError(f"{name}: dtype {dtype} is not a plan's")
    if not isinstance(shape, tuple) or len(shape) > 2 or any(not isinstance(n, int) or n < 0 for n in shape):
        raise ValueError(f"{name}: shape {shape!r}")
    count = int(np.prod(shape, dtype=object))
    offset = buf.tell()
    if count * dtype.itemsize != len(data) - offset:
        raise ValueError(f"{name}: {len(data) - offset} bytes for shape {shape}")
    flat = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    return flat.reshape(shape, order="F" if fortran else "C").copy()


class _Checker:
    """Each check raises PlanError naming the field and what is wrong with it."""

    def __init__(self, path):
        self.path = path

    def fail(self, what: str):
        raise PlanError(f"{self.path}: invalid plan: {what}")

    def names(self, field: str, value, limit: int = bounds.MAX_NAMES) -> list[str]:
        if not isinstance(value, list) or len(value) > limit:
            self.fail(f"`{field}` is not a list of at most {limit} names")
        for v in value:
            if not isinstance(v, str) or len(v) > bounds.MAX_NAME_CHARS:
                self.fail(f"`{field}` holds something that is not a name")
        return value

    def array(self, field: str, a, kind: str, *shape: int) -> np.ndarray:
        if not isinstance(a, np.ndarray) or a.dtype.kind not in _KINDS_FOR[kind]:
            self.fail(f"`{field}` is not an array of {({'b': 'booleans', 'i': 'integers', 'f': 'numbers'})[kind]}")
        if a.shape != shape:
            self.fail(f"`{field}` has shape {a.shape}, the plan's tables need {shape}")
        return a

    def index(self, field: str, a: np.ndarray, lo: int, hi: int) -> None:
        """Every entry in [lo, hi)."""
        if a.size and (int(a.min()) < lo or int(a.max()) >= hi):
            self.fail(f"`{field}` holds an index outside [{lo}, {hi})")

    def within(self, field: str, a: np.ndarray, bound: bounds.Bound) -> None:
        if a.size and not bound.holds(a).all():
            self.fail(f"`{field}` holds a value that is not finite or not {bound.describe()}")


def build_plan(meta: dict, arrays: dict[str, np.ndarray], path) -> "Plan":  # noqa: F821 - see plan.py
    """A checked Plan from what `read_archive` found (the format number already checked)."""
    from .plan import Plan

    c = _Checker(path)
    values: dict = {}
    for f in fields(Plan):
        default = f.default_factory() if f.default_factory is not MISSING else f.default
        if isinstance(default, np.ndarray):
            a = arrays.get(f.name)
            if a is None and f.name.startswith("key_"):  # a plan from before keyframed curves has none
                a = default
            if a is None:
                c.fail(f"`{f.name}` is missing")
            kind = {"b": "b", "i": "i", "u": "i", "f": "f"}[default.dtype.kind]
            if a.dtype.kind not in _KINDS_FOR[kind] or a.ndim != default.ndim:
                c.fail(f"`{f.name}` is not a {default.ndim}-d array of {default.dtype}")
            if kind == "i" and a.size and (int(a.min()) < np.iinfo(default.dtype).min or int(a.max()) > np.iinfo(default.dtype).max):
                c.fail(f"`{f.name}` holds an integer too large")
            values[f.name] = a.astype(default.dtype)
        elif f.name in meta:
            v = meta[f.name]
            if isinstance(default, str):
                if not isinstance(v, str) or len(v) > bounds.MAX_NAME_CHARS:
                    c.fail(f"`{f.name}` is not a name")
            elif isinstance(default, int):
                if type(v) is not int:  # noqa: E721 — JSON true/false are not indices
                    c.fail(f"`{f.name}` is not an integer")
            else:
                c.names(f.name, v, bounds.MAX_CODE if f.name == "prog_text" else bounds.MAX_NAMES)
            values[f.name] = v
    plan = Plan(**values)
    code = plan.code
    if code.shape[1:] != (5,) or len(code) > bounds.MAX_CODE:
        c.fail("`code` is not a table of at most MAX_CODE instructions of 5 integers")
    c.index("code", code[:, 0], 0, len(plan.op_names))  # opcodes of the file's own op table
    unknown = [n for n in plan.op_names if n not in OP_INDEX]
    if unknown:
        c.fail(f"it uses operation {unknown[0]!r}, unknown to this animotion")
    plan._remap_ops()
    check_plan(plan, path)
    return plan


def check_plan(plan, path="plan") -> None:
    """Everything the runtime relies on, or PlanError."""
    from .events import SPECS, Kind
    from .plan import BUILTIN_INPUTS, N_BANDS, RELATIVE

    c = _Checker(path)
    D, I, K = len(plan.dof_names), len(plan.input_names), len(plan.noise_names)
    A, B, F, S = plan.n_actions, plan.n_behaviours, len(plan.filter_names), len(plan.scene_names)
    G, P, KD = len(plan.trig_rate), len(plan.prog_start), len(plan.drive_names)
    NG = len(plan.group_names)

    # DOFs: limits inside the kind's range, a wheel's containing 0 and its rest at 0
    kind = c.array("dof_kind", plan.dof_kind, "i", D)
    c.index("dof_kind", kind, 0, 2)
    for name in ("dof_rest", "dof_lo", "dof_hi"):
        c.within(name, c.array(name, getattr(plan, name), "f", D), bounds.VALUE)
    c.array("dof_filtered", plan.dof_filtered, "b", D)
    rel = kind == RELATIVE
    lo_min = np.where(rel, bounds.KIND_RANGE["relative"][0], bounds.KIND_RANGE["absolute"][0])
    hi_max = np.where(rel, bounds.KIND_RANGE["relative"][1], bounds.KIND_RANGE["absolute"][1])
    if not ((lo_min <= plan.dof_lo) & (plan.dof_lo < plan.dof_hi) & (plan.dof_hi <= hi_max)).all():
        c.fail("a DOF's limits are not LO < HI inside its kind's range")
    if not ((plan.dof_lo <= plan.dof_rest) & (plan.dof_rest <= plan.dof_hi)).all():
        c.fail("a DOF rests outside its limits")
    if (rel & ((plan.dof_lo > 0) | (plan.dof_hi < 0) | (plan.dof_rest != 0))).any():
        c.fail("a relative DOF's limits must contain 0 and it must rest at 0")

    # inputs
    missing = [n for n in BUILTIN_INPUTS if n not in plan.input_names]
    if missing:
        c.fail(f"the built-in input {missing[0]} is missing")
    c.within("input_default", c.array("input_default", plan.input_default, "f", I), bounds.VALUE)
    c.within("input_follow", c.array("input_follow", plan.input_follow, "f", I), bounds.DURATION)
    c.index("input_source", c.array("input_source", plan.input_source, "i", I), -1, I)

    # noise tables and triggers
    c.within("noise_seed", c.array("noise_seed", plan.noise_seed, "i", K), bounds.SEED)
    c.within("trig_rate", c.array("trig_rate", plan.trig_rate, "f", G), bounds.TRIGGER_RATE)
    c.within("trig_gap", c.array("trig_gap", plan.trig_gap, "f", G), bounds.GAP)
    c.within("trig_length", c.array("trig_length", plan.trig_length, "f", G), bounds.DURATION)
    c.index("trig_shape", c.array("trig_shape", plan.trig_shape, "i", G), 0, P)
    c.within("trig_seed", c.array("trig_seed", plan.trig_seed, "i", G), bounds.SEED)

    C = _check_curves(c, plan)
    _check_programs(c, plan, I, K, G, P, C)

    # actions and behaviours
    c.within("action_tempo", c.array("action_tempo", plan.action_tempo, "f", A), bounds.TEMPO)
    mask = c.array("action_mask", plan.action_mask, "b", A, D)
    for name in ("action_low", "action_high", "action_func"):
        table = c.array(name, getattr(plan, name), "i", A, D)
        c.index(name, table, -1, P)
        if (table[mask] < 0).any():
            c.fail(f"`{name}` lacks a program for a mapped DOF")
    c.within("behaviour_weights", c.array("behaviour_weights", plan.behaviour_weights, "f", B, A), bounds.LEVEL)
    c.index("behaviour_group", c.array("behaviour_group", plan.behaviour_group, "i", B), -1, NG)
    c.within("behaviour_rise", c.array("behaviour_rise", plan.behaviour_rise, "f", B), bounds.DURATION)
    c.within("behaviour_fall", c.array("behaviour_fall", plan.behaviour_fall, "f", B), bounds.DURATION)
    c.index("behaviour_filter", c.array("behaviour_filter", plan.behaviour_filter, "i", B), -1, F)
    c.within("inhibit", c.array("inhibit", plan.inhibit, "f", B, B), bounds.LEVEL)
    if type(plan.idle_behaviour) is not int or not -1 <= plan.idle_behaviour < B:  # noqa: E721
        c.fail(f"`idle_behaviour` is not a behaviour's index in [0, {B}) or -1")

    # drives, filters
    c.within("drive_rate", c.array("drive_rate", plan.drive_rate, "f", KD), bounds.DRIVE_RATE)
    c.within("drive_decay", c.array("drive_decay", plan.drive_decay, "f", KD), bounds.DRIVE_DECAY)
    c.index("drive_urge", c.array("drive_urge", plan.drive_urge, "i", KD), 0, B)
    c.within("drive_level", c.array("drive_level", plan.drive_level, "f", KD), bounds.URGE_LEVEL)
    c.within("drive_initial", c.array("drive_initial", plan.drive_initial, "f", KD), bounds.UNIT)
    c.array("drive_sated", plan.drive_sated, "b", KD, B)
    c.within("filter_gains", c.array("filter_gains", plan.filter_gains, "f", F, N_BANDS + 1), bounds.GAIN)

    # scenes: events grouped by scene, in time order, each naming what its kind targets
    c.within("scene_duration", c.array("scene_duration", plan.scene_duration, "f", S), bounds.TIME)
    E = len(plan.ev_time)
    if E > bounds.MAX_EVENTS:
        c.fail(f"{E} scene events, more than {bounds.MAX_EVENTS}")
    ev_scene = c.array("ev_scene", plan.ev_scene, "i", E)
    c.index("ev_scene", ev_scene, 0, S)
    ev_time = c.array("ev_time", plan.ev_time, "f", E)
    c.within("ev_time", ev_time, bounds.TIME)
    if E and ((np.diff(ev_scene) < 0).any() or ((np.diff(ev_scene) == 0) & (np.diff(ev_time) < 0)).any()):
        c.fail("scene events are not in (scene, time) order")
    ev_kind = c.array("ev_kind", plan.ev_kind, "i", E)
    c.index("ev_kind", ev_kind, 0, len(SPECS))
    target = c.array("ev_target", plan.ev_target, "i", E)
    ev_a = c.array("ev_a", plan.ev_a, "f", E)
    c.within("ev_b", c.array("ev_b", plan.ev_b, "f", E), bounds.VALUE)
    c.within("ev_a", ev_a, bounds.VALUE)
    sizes = {"behaviour": B, "input": I, "action": A, "filter": F}
    for k, spec in SPECS.items():  # each kind's target indexes its table; its value within its bound
        if spec.target is None:
            continue
        sel = ev_kind == k
        c.index(f"ev_target of {spec.name} events", target[sel], -1 if spec.none_ok else 0, sizes[spec.target])
        if spec.bound is not None:
            c.within(f"ev_a of {spec.name} events", ev_a[sel], spec.bound)
    sel = ev_kind == Kind.CURVE
    if sel.any() and not ((ev_a[sel] == np.floor(ev_a[sel])) & (ev_a[sel] >= 0) & (ev_a[sel] < C)).all():
        c.fail("`ev_a` of a curve event is not the index of one of the plan's curves")


def _check_curves(c: _Checker, plan) -> int:
    """Keyframed curves: each a run of at least MIN_KEYS strictly increasing finite
    knots inside the key tables, finite cubics, a finite period ≥ 0. Returns their count."""
    start = c.array("key_start", plan.key_start, "i", len(plan.key_start))
    C = len(start)
    length = c.array("key_len", plan.key_len, "i", C)
    period = c.array("key_period", plan.key_period, "f", C)
    N = len(plan.key_time)
    if N > bounds.MAX_KEYS:
        c.fail(f"{N} keyframes, more than {bounds.MAX_KEYS}")
    knots = c.array("key_time", plan.key_time, "f", N)
    coef = c.array("key_coef", plan.key_coef, "f", N, 4)
    c.within("key_time", knots, bounds.KEY_TIME)
    c.within("key_period", period, bounds.Bound(0.0, bounds.MAX_DURATION))
    if not np.isfinite(coef).all():
        c.fail("`key_coef` holds a value that is not finite")
    if C and ((length < bounds.MIN_KEYS).any() or (start < 0).any() or (start.astype(np.int64) + length > N).any()):
        c.fail("a curve's keys lie outside the key tables (or it has fewer than 2)")
    for k in range(C):
        s, n = int(start[k]), int(length[k])
        if not (np.diff(knots[s : s + n]) > 0).all():
            c.fail(f"curve {k}'s key times are not strictly increasing")
    return C


def _check_programs(c: _Checker, plan, I: int, K: int, G: int, P: int, C: int = 0) -> None:
    """Every instruction's operands exist, every register is written before it is read,
    and trigger shapes nest at most MAX_TRIGGER_NESTING deep, without cycles."""
    if P > bounds.MAX_CODE:
        c.fail(f"{P} programs, more than {bounds.MAX_CODE}")
    code = plan.code
    if not isinstance(code, np.ndarray) or code.ndim != 2 or code.shape[1] != 5 or len(code) > bounds.MAX_CODE:
        c.fail("`code` is not a table of at most MAX_CODE instructions of 5 integers")
    c.within("consts", c.array("consts", plan.consts, "f", len(plan.consts)), bounds.Bound(-np.inf, np.inf))
    if len(plan.consts) > bounds.MAX_CODE:
        c.fail("too many constants")
    c.index("code", code[:, 0], 0, len(OPS))
    start = c.array("prog_start", plan.prog_start, "i", P)
    length = c.array("prog_len", plan.prog_len, "i", P)
    nreg = c.array("prog_nreg", plan.prog_nreg, "i", P)
    out = c.array("prog_out", plan.prog_out, "i", P)
    if P and ((start < 0).any() or (length < 1).any() or (start.astype(np.int64) + length > len(code)).any()
              or (nreg < 1).any() or (nreg > bounds.MAX_CODE).any()):
        c.fail("a program's instructions or registers lie outside the code table")
    kinds = [op.kind for op in OPS]
    noise, trigger, keys = (next(i for i, op in enumerate(OPS) if op.name == n) for n in ("noise", "trigger", "keys"))
    uses: list[set[int]] = []  # the triggers each program runs
    for p in range(P):
        written = np.zeros(int(nreg[p]), dtype=bool)
        used: set[int] = set()

        def read(r: int) -> None:
            if not 0 <= r < len(written) or not written[r]:
                c.fail(f"program {p} reads register {r} before it is written")

        for op, dst, a, b, cc in code[int(start[p]) : int(start[p]) + int(length[p])].tolist():
            kind = kinds[op]
            if kind == "const" and not 0 <= a < len(plan.consts):
                c.fail(f"program {p} uses constant {a}, which the plan lacks")
            elif kind == "input" and not 0 <= a < I:
                c.fail(f"program {p} reads input {a}, which the plan lacks")
            elif op == noise and not 0 <= a < K:
                c.fail(f"program {p} uses noise table {a}, which the plan lacks")
            elif op == keys and not 0 <= a < C:
                c.fail(f"program {p} uses curve {a}, which the plan lacks")
            elif op == trigger:
                if not 0 <= a < G:
                    c.fail(f"program {p} uses trigger {a}, which the plan lacks")
                used.add(a)
            args = {"table": (b,), "unary": (a,), "binary": (a, b), "ternary": (a, b, cc)}.get(kind, ())
            for r in args:
                read(r)
            if not 0 <= dst < len(written):
                c.fail(f"program {p} writes register {dst}, beyond its {len(written)}")
            written[dst] = True
        read(int(out[p]))
        uses.append(used)
    # depth of trigger nesting, by iterating "depth(g) = 1 + max depth of the triggers in g's shape"
    shape_uses = [uses[int(plan.trig_shape[g])] for g in range(G)]
    depth = np.ones(G, dtype=np.int64)
    for _ in range(bounds.MAX_TRIGGER_NESTING):
        new = np.array([1 + max((depth[h] for h in shape_uses[g]), default=0) for g in range(G)], dtype=np.int64)
        if np.array_equal(new, depth):
            return
        depth = new
    if G:
        c.fail(f"trigger shapes nest more than {bounds.MAX_TRIGGER_NESTING} deep (or run themselves)")
