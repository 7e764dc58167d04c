"""Plan → a C99 library: `anim.h` (the API and the plan's names) and `anim.c`
(the plan's data and programs as code, then the runtime core).

Everything the plan fixes becomes code or read-only data: each non-constant
program is a C function of (t, inputs) with registers as locals, the
behaviour → action weights, inhibitions, coverage and every (action, DOF)
mapping are unrolled into `anim_compose`, and the small tables (rise/fall,
groups, inputs, drives, triggers, seeds, DOF limits) are const arrays in
flash (PROGMEM on AVR). RAM holds only the moving state: Hermite channels,
trigger cursors, drive levels, noise stream keys.

The filterbank is not exported (see docs/export-c.md): plans that use filters
play unfiltered, and `warnings` says so.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from animotion.files import atomic_path
from animotion.runtime.noise import PERIOD
from animotion.runtime.ops import OPS
from animotion.runtime.plan import Plan
from animotion.runtime.timeline import DEFAULT_TEMPO_WARP

from .c_ops import c_expression, c_float

_KIND = [op.kind for op in OPS]


@dataclass
class CLibrary:
    header: str  # anim.h
    source: str  # anim.c
    warnings: list[str] = field(default_factory=list)

    def write(self, directory: str | Path) -> list[Path]:
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for name, text in (("anim.h", self.header), ("anim.c", self.source)):
            path = out / name
            with atomic_path(path) as tmp:
                Path(tmp).write_text(text)
            paths.append(path)
        return paths


def c_name(name: str) -> str:
    """A C identifier fragment for a plan name: `gaze.x` → `GAZE_X`."""
    s = re.sub(r"[^0-9A-Za-z]+", "_", name).strip("_").upper()
    return s if s and not s[0].isdigit() else f"N{s}"


def _is_constant(plan: Plan, p: int) -> bool:
    code = plan.program(p)
    return len(code) == 1 and _KIND[code[0][0]] == "const"


def _value(plan: Plan, p: int, call: str) -> str:
    """A program's value as C: its constant's literal, or a call of its function."""
    if _is_constant(plan, p):
        return c_float(plan.consts[plan.program(p)[0][2]])
    return f"anim_p{p}({call}, in)"


def _program(plan: Plan, p: int) -> str:
    code = plan.program(p)
    nreg = int(plan.prog_nreg[p])
    text = plan.prog_text[p] if p < len(plan.prog_text) else ""
    comment = text.replace("*/", "* /")
    lines = [f"/* {comment} */" if comment else f"/* p{p} */",
             f"static float anim_p{p}(float t, const float *in) {{"]
    lines.append("    float " + ", ".join(f"r{r}" for r in range(nreg)) + ";")
    uses_t = uses_in = False
    for op, dst, a, b, c in code:
        spec = OPS[op]
        shape = f"anim_p{int(plan.trig_shape[a])}" if spec.name == "trigger" else ""
        rhs = c_expression(spec, int(a), int(b), int(c), consts=plan.consts, shape=shape)
        uses_t |= spec.kind == "time"
        uses_in |= spec.kind == "input" or spec.name == "trigger"
        lines.append(f"    r{dst} = {rhs};")
    lines.append(f"    return r{plan.prog_out[p]};")
    lines.append("}")
    unused = [v for v, used in (("t", uses_t), ("in", uses_in)) if not used]
    if unused:
        lines.insert(3, "    " + " ".join(f"(void){v};" for v in unused))
    return "\n".join(lines)


def _programs(plan: Plan) -> str:
    """Every non-constant program, callees (trigger shapes) before their callers."""
    done: set[int] = set()
    out: list[str] = []

    def emit(p: int) -> None:
        if p in done or _is_constant(plan, p):
            return
        done.add(p)
        for op, _dst, a, _b, _c in plan.program(p):
            if OPS[op].name == "trigger":
                emit(int(plan.trig_shape[a]))
        out.append(_program(plan, p))

    for p in range(len(plan.prog_start)):
        emit(p)
    return "\n\n".join(out)


def _array(ctype: str, name: str, values, fmt=str) -> str:
    vals = list(values)
    if not vals:
        return f"/* {name}: none */"
    return f"static const {ctype} {name}[{len(vals)}] ANIM_ROM = {{{', '.join(fmt(v) for v in vals)}}};"


def _seed_pairs(name: str, seeds: np.ndarray) -> str:
    if len(seeds) == 0:
        return f"/* {name}: none */"
    rows = []
    for s in seeds:
        u = int(s) & 0xFFFFFFFFFFFFFFFF
        rows.append(f"{{0x{u & 0xFFFFFFFF:08X}UL, 0x{u >> 32:08X}UL}}")
    return f"static const uint32_t {name}[{len(rows)}][2] ANIM_ROM = {{{', '.join(rows)}}};"


def _tables(plan: Plan) -> str:
    f = c_float
    parts = [
        _array("float", "anim_rest_pose", plan.dof_rest, f),
        _array("float", "anim_lo", plan.dof_lo, f),
        _array("float", "anim_hi", plan.dof_hi, f),
        _array("float", "anim_rise", plan.behaviour_rise, f),
        _array("float", "anim_fall", plan.behaviour_fall, f),
        _array("int8_t", "anim_group", plan.behaviour_group),
        _array("float", "anim_tempo", plan.action_tempo, f),
        _array("float", "anim_input_default", plan.input_default, f),
        _array("float", "anim_input_follow", plan.input_follow, f),
        _array("int8_t", "anim_input_source", plan.input_source),
        _seed_pairs("anim_noise_seed", plan.noise_seed),
        _array("float", "anim_trig_rate", plan.trig_rate, f),
        _array("float", "anim_trig_gap", plan.trig_gap, f),
        _array("float", "anim_trig_length", plan.trig_length, f),
        _seed_pairs("anim_trig_seed", plan.trig_seed),
        _array("float", "anim_drive_rate", plan.drive_rate, f),
        _array("float", "anim_drive_decay", plan.drive_decay, f),
        _array("int8_t", "anim_drive_urge", plan.drive_urge),
        _array("float", "anim_drive_level", plan.drive_level, f),
        _array("float", "anim_drive_initial", plan.drive_initial, f),
    ]
    if len(plan.drive_names):
        rows = ", ".join("{" + ", ".join(str(int(v)) for v in row) + "}" for row in plan.drive_sated)
        parts.append(f"static const uint8_t anim_sated[{len(plan.drive_names)}][{plan.n_behaviours}] ANIM_ROM = {{{rows}}};")
    return "\n".join(parts)


def _compose(plan: Plan) -> str:
    """The compositor unrolled for this plan (runtime/compositor.py, same operation order)."""
    B, A, D = plan.n_behaviours, plan.n_actions, plan.n_dofs
    L = ["static void anim_compose(float t, const float *in, float *out) {", "    (void)in;"]
    L.append(f"    float act[{B}], pres[{B}], num[{D}], den[{D}], w;")
    L.append(f"    for (uint8_t b = 0; b < {B}; b++) {{")
    L.append("        act[b] = anim_max(anim_pos(&S.act[b], t), 0.0f);")
    L.append("        pres[b] = anim_unit(anim_pos(&S.presence[b], t));")
    L.append("    }")
    rows, cols = np.nonzero(plan.inhibit)
    if len(rows):
        L.append("    /* lateral inhibition: factors from the activations before any is applied */")
        held = sorted(set(int(b) for b in cols))
        for b in held:
            L.append(f"    float fac{b} = 1.0f;")
        for a, b in zip(rows, cols):
            L.append(f"    fac{b} *= 1.0f - anim_smoothstep({c_float(plan.inhibit[a, b])} * act[{a}]);")
        for b in held:
            L.append(f"    act[{b}] *= fac{b}; pres[{b}] *= fac{b};")
    L.append(f"    for (uint8_t d = 0; d < {D}; d++) {{ num[d] = 0.0f; den[d] = 0.0f; }}")
    for a in range(A):
        terms = [f"act[{b}] * {c_float(plan.behaviour_weights[b, a])}" for b in np.flatnonzero(plan.behaviour_weights[:, a])]
        dofs = np.flatnonzero(plan.action_mask[a])
        if not terms or not len(dofs):
            continue
        L.append(f"    /* {plan.action_names[a]} */")
        L.append(f"    w = {' + '.join(terms)};")
        L.append("    if (w > 0.0f) {")
        L.append(f"        float ph = anim_phase({a}, t), lo, hi, v;")
        for d in dofs:
            lo = _value(plan, int(plan.action_low[a, d]), "ph")
            hi = _value(plan, int(plan.action_high[a, d]), "ph")
            fn = _value(plan, int(plan.action_func[a, d]), "ph")
            L.append(f"        lo = {lo}; hi = {hi};")
            L.append(f"        v = lo + (hi - lo) * {fn}; v *= w; num[{d}] += v; den[{d}] += w;  /* {plan.dof_names[d]} */")
        L.append("    }")
    covers = ((plan.behaviour_weights > 0).astype(float) @ plan.action_mask.astype(float)) > 0  # [B, D]
    L.append("    /* the convex sum; coverage eases uncovered DOFs to rest; nothing outside the limits or NaN leaves */")
    for d in range(D):
        bs = np.flatnonzero(covers[:, d])
        u = " + ".join(f"pres[{b}]" for b in bs) if len(bs) else "0.0f"
        L.append(f"    {{ float rest = ANIM_F(anim_rest_pose[{d}]), x = den[{d}] > 0.0f ? num[{d}] / den[{d}] : rest;")
        L.append(f"      float u = anim_min({u}, 1.0f), kappa = 1.0f - (1.0f - u) * (1.0f - u);")
        L.append("      if (!(kappa >= 1.0f)) x = rest + kappa * (x - rest);")
        L.append("      if (!(x - x == 0.0f)) x = rest;")
        L.append(f"      out[{d}] = anim_clamp(x, ANIM_F(anim_lo[{d}]), ANIM_F(anim_hi[{d}])); }}")
    L.append("}")
    return "\n".join(L)


def _names(prefix: str, names, keep=None) -> list[str]:
    out, seen = [], set()
    for i, n in enumerate(names):
        if keep is not None and not keep(i):
            continue
        ident = f"ANIM_{prefix}_{c_name(n)}"
        if ident in seen:
            ident = f"{ident}_{i}"
        seen.add(ident)
        out.append(f"#define {ident} {i}  /* {n} */")
    return out


def _header(plan: Plan) -> str:
    guard = "ANIM_H"
    L = [
        f"/* animotion plan `{plan.robot}` as C (generated by `animotion export --target c`; do not edit) */",
        f"#ifndef {guard}", f"#define {guard}", "", "#include <stdint.h>", "",
        "#ifndef ANIM_TEMPO  /* 1: anim_set_tempo() and tempo matching (costs RAM per action) */",
        "#define ANIM_TEMPO 1", "#endif", "",
        f"#define ANIM_N_DOFS {plan.n_dofs}",
        f"#define ANIM_N_BEHAVIOURS {plan.n_behaviours}",
        f"#define ANIM_N_INPUTS {len(plan.input_names)}",
        f"#define ANIM_N_ACTIONS {plan.n_actions}",
        f"#define ANIM_N_DRIVES {len(plan.drive_names)}", "",
        "/* DOFs: anim_step() writes out[ANIM_N_DOFS] in this order, normalized, inside each DOF's range */",
        *[line + f" [{plan.dof_lo[i]:g}, {plan.dof_hi[i]:g}] rest {plan.dof_rest[i]:g}" for i, line in enumerate(_names("DOF", plan.dof_names))],
        "", "/* behaviours, for anim_select() */", *_names("BEHAVIOUR", plan.behaviour_names),
        "", "/* inputs, for anim_set_input() (lagged copies follow their source by themselves) */",
        *_names("INPUT", plan.input_names, keep=lambda i: plan.input_source[i] < 0),
        "", "/* actions, for anim_set_tempo() */", *_names("ACTION", plan.action_names),
        "", "/* drives, for anim_drive() */", *_names("DRIVE", plan.drive_names),
        "",
        "#ifdef __cplusplus", 'extern "C" {', "#endif",
        "void anim_init(uint32_t seed);                 /* start at t = 0; seed as the Python runtime's `seed` */",
        "void anim_select(int behaviour);               /* raise to 1 (a group's others fall to 0) */",
        "void anim_select_level(int behaviour, float level);",
        "void anim_release(int behaviour);              /* lower to 0 */",
        "void anim_rest(void);                          /* lower every behaviour: ease to the rest pose */",
        "void anim_set_input(int input, float value);   /* gaze.x, drive.forward, … */",
        "#if ANIM_TEMPO", "void anim_set_tempo(int action, float multiplier);", "#endif",
        "#if ANIM_N_DRIVES", "float anim_drive(int drive);                   /* level in [0, 1] now */", "#endif",
        "/* the frame at time t (seconds, never decreasing); commands act at the last step's t */",
        "void anim_step(float t, float out[]);",
        "#ifdef __cplusplus", "}", "#endif", f"#endif /* {guard} */", "",
    ]
    return "\n".join(L)


def _prelude(plan: Plan) -> str:
    return "\n".join([
        f"/* animotion plan `{plan.robot}` as C99 (generated by `animotion export --target c`; do not edit).",
        " * Single precision; no malloc; libm: sinf and cosf only. */",
        "#include <stdint.h>",
        "#include <math.h>",
        '#include "anim.h"',
        "",
        "#ifdef __AVR__  /* read-only tables stay in flash */",
        "#include <avr/pgmspace.h>",
        "#define ANIM_ROM PROGMEM",
        "#define ANIM_F(x) pgm_read_float(&(x))",
        "#define ANIM_B(x) ((int8_t)pgm_read_byte(&(x)))",
        "#define ANIM_U32(x) pgm_read_dword(&(x))",
        "#else",
        "#define ANIM_ROM",
        "#define ANIM_F(x) (x)",
        "#define ANIM_B(x) (x)",
        "#define ANIM_U32(x) (x)",
        "#endif",
        "",
        f"#define ANIM_NB {plan.n_behaviours}",
        f"#define ANIM_NA {plan.n_actions}",
        f"#define ANIM_NI {len(plan.input_names)}",
        f"#define ANIM_NK {len(plan.noise_names)}",
        f"#define ANIM_NG {len(plan.trig_rate)}",
        f"#define ANIM_ND {len(plan.drive_names)}",
        f"#define ANIM_NOISE_PERIOD {PERIOD}u",
        f"#define ANIM_TEMPO_WARP {c_float(DEFAULT_TEMPO_WARP)}",
        "",
    ])


def export_c(plan: Plan) -> CLibrary:
    """The plan as a C library (see the module docstring)."""
    if plan.n_behaviours == 0 or plan.n_dofs == 0:
        raise ValueError("the plan has no behaviours or no DOFs: nothing to export")
    if max(plan.n_behaviours, plan.n_actions, len(plan.input_names), len(plan.trig_rate), len(plan.noise_names)) > 127:
        raise ValueError("more than 127 behaviours, actions, inputs, triggers or noise tables: too big for the C target")
    warnings = []
    used = [int(f) for f in plan.behaviour_filter if f >= 0]
    if len(plan.filter_names):
        who = [plan.behaviour_names[b] for b in np.flatnonzero(plan.behaviour_filter >= 0)]
        warnings.append(
            "filters are not exported: the board plays every behaviour unfiltered"
            + (f" ({', '.join(who)} use a filter)" if used else "")
        )
    if len(plan.scene_names):
        warnings.append(f"scenes are not exported ({', '.join(plan.scene_names)}): the board takes commands through the API")
    core = resources.files("animotion.codegen").joinpath("c/anim_core.c").read_text()
    source = "\n\n".join([
        _prelude(plan),
        "/* ---- the plan's tables ---- */\n" + _tables(plan),
        core,
        "/* ---- the plan's programs ---- */\n" + _programs(plan),
        "/* ---- the motion compositor for this plan ---- */\n" + _compose(plan),
    ]) + "\n"
    return CLibrary(_header(plan), source, warnings)
