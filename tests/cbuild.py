"""Build an exported C library for the host with the system C compiler and
drive it from Python: a small harness reads commands on stdin and prints
frames, so tests and benchmarks run the real generated C, not a model of it.

Script lines (one per frame or command, applied in order):
    step T            anim_step(T) and print the frame (D numbers, %.9g)
    select B LEVEL    anim_select_level
    release B | rest | input I V | tempo A X
    time N T          N steps at times T, T + 1/30 … print nothing; then the mean µs per step

As a drive fires its urge (the library's ANIM_URGE_HOOK), the harness prints
`urge K T`: the drive and the time, between the frames.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

from animotion.codegen.c_export import export_c
from animotion.runtime.plan import Plan

HARNESS = r"""
#include <stdio.h>
#include <string.h>
#include <time.h>
#include "anim.h"
void harness_urge(int drive, float t) { printf("urge %d %.9g\n", drive, (double)t); }
int main(int argc, char **argv) {
    float out[ANIM_N_DOFS > 0 ? ANIM_N_DOFS : 1];
    char cmd[32];
    anim_init(argc > 1 ? (uint32_t)strtoul(argv[1], 0, 10) : 0u);
    while (scanf("%31s", cmd) == 1) {
        if (!strcmp(cmd, "step")) {
            double t; if (scanf("%lf", &t) != 1) return 2;
            anim_step((float)t, out);
            for (int d = 0; d < ANIM_N_DOFS; d++) printf(d ? " %.9g" : "%.9g", (double)out[d]);
            printf("\n");
        } else if (!strcmp(cmd, "select")) {
            int b; double v; if (scanf("%d %lf", &b, &v) != 2) return 2; anim_select_level(b, (float)v);
        } else if (!strcmp(cmd, "release")) {
            int b; if (scanf("%d", &b) != 1) return 2; anim_release(b);
        } else if (!strcmp(cmd, "rest")) {
            anim_rest();
        } else if (!strcmp(cmd, "input")) {
            int i; double v; if (scanf("%d %lf", &i, &v) != 2) return 2; anim_set_input(i, (float)v);
#if ANIM_TEMPO
        } else if (!strcmp(cmd, "tempo")) {
            int a; double x; if (scanf("%d %lf", &a, &x) != 2) return 2; anim_set_tempo(a, (float)x);
#endif
        } else if (!strcmp(cmd, "time")) {
            long n; double t0; if (scanf("%ld %lf", &n, &t0) != 2) return 2;
            struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
            for (long i = 0; i < n; i++) anim_step((float)(t0 + i / 30.0), out);
            clock_gettime(CLOCK_MONOTONIC, &b);
            printf("%.6f\n", ((b.tv_sec - a.tv_sec) * 1e6 + (b.tv_nsec - a.tv_nsec) / 1e3) / n);
        } else return 2;
        fflush(stdout);
    }
    return 0;
}
"""
HARNESS = HARNESS.replace("#include <time.h>", "#include <time.h>\n#include <stdlib.h>")

CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-D_POSIX_C_SOURCE=199309L",
          "-DANIM_URGE_HOOK=harness_urge"]


def compiler() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def build_host(plan: Plan, directory: Path, defines: tuple[str, ...] = ()) -> Path:
    """Export `plan` into `directory`, compile it with the harness; the executable's path."""
    directory = Path(directory)
    export_c(plan).write(directory)
    (directory / "harness.c").write_text(HARNESS)
    exe = directory / "harness"
    cmd = [compiler(), *CFLAGS, *(f"-D{d}" for d in defines), "-o", str(exe),
           str(directory / "harness.c"), str(directory / "anim.c"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode:
        raise RuntimeError(f"the generated C does not compile:\n{res.stderr[-4000:]}")
    return exe


def run_host(exe: Path, script: list[str], seed: int = 0) -> list[str]:
    """Run the harness on script lines; its output lines."""
    res = subprocess.run([str(exe), str(seed)], input="\n".join(script) + "\n", capture_output=True, text=True,
                         timeout=120, check=True)
    return res.stdout.splitlines()


def _frames(lines: list[str]) -> np.ndarray:
    rows = [[float(v) for v in line.split()] for line in lines if not line.startswith("urge ")]
    return np.array(rows, dtype=np.float64)


def _urges(lines: list[str]) -> list[tuple[int, float]]:
    return [(int(k), float(t)) for _, k, t in (line.split() for line in lines if line.startswith("urge "))]


def frames(exe: Path, script: list[str], seed: int = 0) -> np.ndarray:
    """The frames a script's `step` lines print, as [N, D]."""
    return _frames(run_host(exe, script, seed))


# ---------------------------------------------------------------- the Python side
def unfiltered(plan: Plan) -> Plan:
    """The plan as the board plays it: without its filters (the C target has no filterbank)."""
    import dataclasses

    return dataclasses.replace(
        plan, filter_names=[], filter_gains=np.zeros((0, plan.filter_gains.shape[1])),
        behaviour_filter=np.full(plan.n_behaviours, -1, dtype=np.int32),
        scene_names=[], scene_duration=np.zeros(0), ev_scene=np.zeros(0, dtype=np.int32),
        ev_time=np.zeros(0), ev_kind=np.zeros(0, dtype=np.int32), ev_target=np.zeros(0, dtype=np.int32),
        ev_a=np.zeros(0), ev_b=np.zeros(0),
    )


def compare(plan: Plan, exe: Path, commands: dict[int, list[tuple]], n: int, rate: float = 30.0, seed: int = 0):
    """(C frames, Runtime.render frames clipped to the limits) for n frames, with
    commands[k] = [(kind, target, value), …] issued right after frame k (so at its time).
    kind: "select" (value = level), "release", "rest", "input", "tempo"."""
    c, py, _, _ = compare_urges(plan, exe, commands, n, rate, seed)
    return c, py


def compare_urges(plan: Plan, exe: Path, commands: dict[int, list[tuple]], n: int, rate: float = 30.0, seed: int = 0):
    """`compare`, and the drives' firings on each side: [(drive, time), …] in C and in Python."""
    from animotion.runtime.engine import Runtime
    from animotion.runtime.plan import EV_RELEASE, EV_REST, EV_SELECT, EV_SET, EV_TEMPO
    from animotion.runtime.timeline import Event

    kinds = {"select": EV_SELECT, "release": EV_RELEASE, "rest": EV_REST, "input": EV_SET, "tempo": EV_TEMPO}
    rt = Runtime(unfiltered(plan), rate=rate, seed=seed)
    script = [f"{kind} {target} {value!r}".replace(" None", "") for kind, target, value in commands.get(-1, [])]
    for kind, target, value in commands.get(-1, []):  # before the first frame: at t = 0
        rt.timeline.insert(Event(0.0, kinds[kind], -1 if target is None else target, 0.0 if value is None else value))
    for k in range(n):
        t = k / rate
        script.append(f"step {t!r}")
        for kind, target, value in commands.get(k, []):
            script.append(" ".join(str(v) for v in (kind, target, value) if v is not None))
            rt.timeline.insert(Event(t, kinds[kind], -1 if target is None else target, 0.0 if value is None else value))
    lines = run_host(exe, script, seed)
    py = np.clip(rt.render_frames(n, with_activations=False).values, plan.dof_lo, plan.dof_hi)
    py_urges = [(int(e.b), e.time) for e in rt.timeline.events if e.derived and e.time <= (n - 1) / rate]
    return _frames(lines), py, _urges(lines), py_urges


def worst(plan: Plan, c: np.ndarray, py: np.ndarray) -> tuple[float, int, int]:
    """Worst |C − Python| as a fraction of each DOF's range, and where (frame, DOF)."""
    err = np.abs(c - py) / (plan.dof_hi - plan.dof_lo)
    k, d = np.unravel_index(int(np.argmax(err)), err.shape)
    return float(err[k, d]), int(k), int(d)
