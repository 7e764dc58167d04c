"""Front-end speed: start-up as whole processes, lint + compile, and linear-time diagnostics.

    python benchmarks/compile.py [--quick]

Each figure is printed beside its goal, with a ratio against a baseline
measured in the same run:

- whole processes (median of several runs, at least 5; `--quick` 2), run the
  way a user runs them: the `animotion` console script of this interpreter
  (and, for the start-ups, `python -m animotion` beside it). Baseline:
  `python -c "import numpy"`, run in turns with each case (the load of a shared
  machine changes from case to case), and the goal behind the start-ups: within
  100 ms of it (their cpu goal). The cases: `animotion --help` (goal 150 ms),
  `animotion lint library/pet.act` (250 ms), the start of `animotion run
  robot.plan` (what it imports and the plan loaded; no motor process) and
  compiling the generated 1000-action program (1 s);
- those run with the package's .pyc, as an installed package has them: the
  package's folders are byte-compiled first (`compileall`) and the processes
  run without PYTHONDONTWRITEBYTECODE; one more row gives the lint with
  PYTHONDONTWRITEBYTECODE set and no .pyc of the package (as after an edit in a
  session that sets it; measured first, its .pyc removed);
  the header says whether the install is editable (setuptools' finder runs at
  every start) or not (what users get);
- the parser ready in a process: the committed tables loaded by the committed
  standalone runtime, against the strict grammar build every process used to pay;
- lint + compile of the 1000-action program in-process, against Lark's Earley
  parser on the same text;
- diagnostics in linear time: a program with n unused functions (n warnings)
  and one with 10 n; goal: 10x the input takes at most 12x the time.

`--vs CHECKOUT [--vs-python PYTHON]` also times the whole-process cases of
another checkout (e.g. the main branch, run by the interpreter it is installed
in), the two taking turns run by run, and prints each figure as
"before -> after" beside its goal.
"""
from __future__ import annotations

import argparse
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from processes import whole_process

ROOT = Path(__file__).resolve().parent.parent
N_DOFS, N_ACTIONS, N_BEHAVIOURS = 12, 1000, 100


def generate(seed: int = 0) -> str:
    rnd = random.Random(seed)
    out = ["robot bench {"]
    out += [f"    dof D{d} absolute rest 0.5" for d in range(N_DOFS - 2)]
    out += ["    dof LEFTWHEEL relative", "    dof RIGHTWHEEL relative", "}"]
    out += [f"noise NOISE{k} seed {k}" for k in range(1, 4)]
    out += ["function BREATH = 0.8 * rsin(t / 3) + 0.2 * NOISE1",
            "function BLINK = trigger(rcos, rate 0.3 /s, gap 2 s, length 0.25 s)"]
    funcs = ["rsin", "rcos", "NOISE1", "NOISE2", "NOISE3", "BREATH", "BLINK", "rsin(t / 2)", "0.5 + 0.5 * sin(t * 3)",
             "clamp(NOISE2 * 1.2, 0, 1)", "follow(gaze.x, 0.4 s)"]
    for a in range(N_ACTIONS):
        out.append(f"action ACTION A{a} tempo {rnd.choice([1, 1.5, 2])} {{")
        for d in rnd.sample(range(N_DOFS - 2), 3):
            lo = round(rnd.uniform(0, 0.5), 2)
            out.append(f"    (D{d}, {lo}, {lo + 0.3:.2f}, {rnd.choice(funcs)})")
        out.append("}")
    for b in range(N_BEHAVIOURS):
        items = ",\n    ".join(f"[ACTION A{a}, {rnd.choice([0.05, 0.5, 1.0])}]" for a in range(b * 10, b * 10 + 10))
        group = f" group g{b % 4}" if b % 2 else ""
        out.append(f"behaviour B{b}{group} rise 0.6 s {{\n    {items}\n}}")
    out.append("scene demo {\n" + "\n".join(f"    at {i} s B{i}" for i in range(N_BEHAVIOURS)) + "\n}")
    return "\n".join(out) + "\n"


def unused_functions(n: int) -> str:
    """A valid program with `n` functions nothing uses: n W-warnings to report."""
    out = ["robot r {", "    dof A absolute rest 0.5", "}", "action MOVE { (A, 0.2, 0.8, rsin) }",
           "behaviour GO { [MOVE, 1.0] }"]
    out += [f"function F{i} = rsin(t / 3)" for i in range(n)]
    return "\n".join(out) + "\n"


def row(label: str, value: float, goal: float | None, base: float | None, base_label: str, unit: str = "ms",
        before: float | None = None) -> None:
    scale = 1e3 if unit == "ms" else 1.0
    g = f"goal <= {goal * scale:.4g} {unit}: {'met' if value <= goal else 'NOT met'}" if goal is not None else ""
    r = f"{value / base:5.2f}x {base_label}" if base else ""
    shown = f"{value * scale:8.1f} {unit}" if before is None else f"{before * scale:6.0f} -> {value * scale:4.0f} {unit}"
    print(f"  {label:<44} {shown}   {g:<28} {r}")


def taking_turns(a: list[str], b: list[str], runs: int, cwd_a: Path, cwd_b: Path,
                 env: dict[str, str] | None = None) -> tuple[tuple[float, float], ...]:
    """Median (wall, cpu) of `a` and of `b`, run alternately so both see the same machine load."""
    whole_process(a, 1, warmup=0, cwd=cwd_a, env=env), whole_process(b, 1, warmup=0, cwd=cwd_b, env=env)  # warm-ups
    got: tuple[list, list] = ([], [])
    for _ in range(runs):
        got[0].append(whole_process(a, 1, warmup=0, cwd=cwd_a, env=env))
        got[1].append(whole_process(b, 1, warmup=0, cwd=cwd_b, env=env))
    return tuple((statistics.median(w for w, _ in g), statistics.median(c for _, c in g)) for g in got)


def entry_point(py: str) -> tuple[list[str], str]:
    """How a user starts animotion with interpreter `py`: its environment's console script
    (the `animotion` the install made), else `py -m animotion`."""
    script = Path(py).with_name("animotion")
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)], "animotion (console script)"
    return [py, "-m", "animotion"], "python -m animotion (no console script found)"


def package_folders() -> list[Path]:
    """The folders the animotion packages are imported from (in the source tree when editable)."""
    import importlib.util

    found = []
    for name in ("animotion", "animotion.dsl", "animotion.compiler", "animotion.runtime", "animotion.grammar",
                 "animotion.library", "animotion.codegen"):
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.submodule_search_locations:
            found += [Path(p) for p in spec.submodule_search_locations]
    return found


def with_pyc() -> dict[str, str]:
    """The environment of a start with .pyc, as an installed package has: the package byte-compiled
    now (its __pycache__ folders are ignored by git), PYTHONDONTWRITEBYTECODE unset."""
    import compileall

    for folder in package_folders():
        compileall.compile_dir(str(folder), quiet=1)
    return {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def without_pyc() -> dict[str, str]:
    """A start after an edit, as this session's environment runs it: no .pyc of the package (this
    interpreter's are removed; `with_pyc` writes them again), none written (PYTHONDONTWRITEBYTECODE)."""
    import importlib.util

    for folder in package_folders():
        for source in folder.glob("*.py"):
            Path(importlib.util.cache_from_source(str(source))).unlink(missing_ok=True)
    return {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}


RUN_START = """\
import sys
from animotion.cli.common import load_program, one_blas_thread
one_blas_thread()  # as the CLI's main does, before numpy loads
from animotion.cli.run import command
from animotion.runtime.engine import Runtime
from animotion.runtime.motor.process import MotorProcess
plan, _ = load_program(sys.argv[1])
Runtime(plan, rate=30.0, behaviour=plan.behaviour_names[0], idle=True)
"""


def report_startup(runs: int, tmp: Path, vs: Path | None = None, vs_python: str = "python3") -> None:
    py = sys.executable
    bench, plan = tmp / "bench.act", tmp / "robot.plan"
    bench.write_text(generate())
    user, how = entry_point(py)
    pet = str(ROOT / "library" / "pet.act")
    after_edit = whole_process([*user, "lint", pet], runs, cwd=tmp, env=without_pyc()) if vs is None else None
    env = with_pyc()
    editable = any(ROOT in f.parents or f == ROOT for f in package_folders())
    proc = subprocess.run([*user, "compile", pet, "-o", str(plan)], cwd=tmp, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"could not compile library/pet.act: {proc.stderr.strip()[-300:]}")

    def timed(argv: list[str], environ: dict[str, str] = env) -> tuple[float, float]:
        # run from an empty folder: `python -m` / `-c` put the working directory first on sys.path, and
        # the checkout's own animotion/ folder there would hide a non-editable install
        return whole_process(argv, runs, cwd=tmp, env=environ)

    numpy_argv = [py, "-c", "import numpy"]
    numpy, numpy_cpu = timed(numpy_argv)
    print(f"whole processes, median of {runs} wall times (baseline: `python -c \"import numpy\"` = {numpy * 1e3:.0f} ms,"
          f" cpu {numpy_cpu * 1e3:.0f} ms); interpreter {py}")
    print(f"  run as: {how}; with .pyc (compileall, PYTHONDONTWRITEBYTECODE unset) unless a row says not;"
          f" install: {'editable (its finder is imported at every start)' if editable else 'not editable'}")
    if vs is None:
        print("  each case takes turns with `import numpy`, run by run, and is compared with that numpy"
              " (this machine's load changes from case to case)")
    # (label, arguments after the entry point or a whole argv, wall goal (None: numpy's + 100 ms), cpu goal
    # (None: numpy's cpu + 100 ms, the goal behind every start-up), also as python -m)
    cases = [("animotion --help", ["--help"], 0.150, None, True),
             ("animotion lint library/pet.act", ["lint", pet], 0.250, None, True),
             ("run robot.plan: its start (imports, plan)", [py, "-c", RUN_START, str(plan)], None, None, False),
             (f"animotion compile ({N_ACTIONS} actions)", ["compile", str(bench), "-o", str(tmp / "bench.plan")], 1.0, 1.0,
              False)]
    for label, args, goal, cpu_goal, also_m in cases:
        argv = args if args[0] == py else [*user, *args]
        if vs is None:
            (wall, cpu), (base, base_cpu) = taking_turns(argv, numpy_argv, runs, tmp, tmp, env)
            row(label, wall, base + 0.100 if goal is None else goal, base, "import numpy")
            row("  its cpu time", cpu, base_cpu + 0.100 if cpu_goal is None else cpu_goal, base_cpu, "numpy's cpu")
            if also_m and user[0] != py:
                (wall, cpu), (base, _) = taking_turns([py, "-m", "animotion", *args], numpy_argv, runs, tmp, tmp, env)
                row("  the same as python -m animotion", wall, goal, base, "import numpy")
            continue
        theirs = [vs_python, *argv[1:]] if args[0] == py else [vs_python, "-m", "animotion", *args]
        (wall, cpu), (wall0, cpu0) = taking_turns(argv, theirs, runs, tmp, vs, env)
        row(label, wall, numpy + 0.100 if goal is None else goal, numpy, "import numpy", before=wall0)
        row("  its cpu time", cpu, numpy_cpu + 0.100 if cpu_goal is None else cpu_goal, numpy_cpu, "numpy's cpu",
            before=cpu0)
    if after_edit is not None:
        wall, cpu = after_edit
        row("lint without .pyc (PYTHONDONTWRITEBYTECODE)", wall, None, numpy, "import numpy")
        row("  its cpu time", cpu, None, numpy_cpu, "numpy's cpu")


def report_parser() -> None:
    from animotion.grammar import act_tables, lark_standalone, tables

    t0 = time.perf_counter()
    lark_standalone.Lark._load_from_dict(act_tables.DATA, act_tables.MEMO)
    load = time.perf_counter() - t0
    t0 = time.perf_counter()
    tables.build_strict()
    build = time.perf_counter() - t0
    print("parser ready, in-process (baseline: the strict grammar build each process used to run)")
    print("  (the start-ups above no longer import the lark package: the standalone runtime loads the tables)")
    row("load the committed tables", load, None, build, "strict build")
    row("strict build (interegular collision check)", build, None, None, "")


def report_compile() -> None:
    from lark import Lark

    from animotion.compiler import compile_source
    from animotion.dsl import grammar, parse

    text = generate()
    grammar()
    t0 = time.perf_counter()
    result = compile_source(text, "<bench>")
    total = time.perf_counter() - t0
    assert result.plan is not None, result.diagnostics[:3]
    t0 = time.perf_counter()
    parse(text, "<bench>")
    parsing = time.perf_counter() - t0
    earley = Lark.open_from_package("animotion.grammar", "act.lark", parser="earley", propagate_positions=True)
    t0 = time.perf_counter()
    earley.parse(text)
    baseline = time.perf_counter() - t0
    plan = result.plan
    print(f"lint + compile in-process: {len(text.splitlines())} lines, {plan.n_actions} actions, "
          f"{plan.n_behaviours} behaviours, {len(result.diagnostics)} lint warnings")
    row("lint + compile", total, 1.0, baseline, "Earley parse alone")
    print(f"  {'  of which parsing':<44} {parsing * 1e3:8.1f} ms   ({parsing / total:.0%})")


def report_scaling(n: int, repeats: int) -> None:
    from animotion.compiler import compile_source
    from animotion.diagnostics import format_text

    def lint(k: int) -> float:
        text = unused_functions(k)
        best = float("inf")
        for _ in range(repeats):  # the best of a few: this machine's noise only ever adds time
            t0 = time.perf_counter()
            result = compile_source(text, "u.act")
            out = format_text(result.diagnostics, result.sources)
            best = min(best, time.perf_counter() - t0)
            assert out.count("warning[") >= k, "expected a warning per unused function"
        return best

    # with the collector's threshold `animotion lint` runs with (cli/common.py: front_end_process;
    # this process has numpy already, where that function leaves the setting alone)
    import gc

    from animotion.cli.common import FRONT_END_GEN0

    before = gc.get_threshold()
    gc.set_threshold(FRONT_END_GEN0, *before[1:])
    try:
        lint(n // 10)  # warm caches
        small, big = lint(n), lint(10 * n)
    finally:
        gc.set_threshold(*before)
    print(f"diagnostics in linear time: lint and print n = {n} and 10 n = {10 * n} unused functions"
          f" (best of {repeats})")
    row(f"n = {n}", small, None, None, "", unit="s")
    print(f"  {f'10 n = {10 * n}':<44} {big:8.2f} s    "
          f"{'goal <= 12x n: ' + ('met' if big <= 12 * small else 'NOT met'):<28} {big / small:5.2f}x n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer runs, smaller inputs (a smoke run: noisy figures)")
    ap.add_argument("--vs", type=Path, metavar="CHECKOUT", help="also time another checkout's whole processes (before -> after)")
    ap.add_argument("--vs-python", default="python3", metavar="PYTHON", help="the interpreter CHECKOUT is installed in")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        report_startup(2 if args.quick else 7, Path(tmp), args.vs, args.vs_python)
    print()
    report_parser()
    print()
    report_compile()
    print()
    report_scaling(400 if args.quick else 1600, 2 if args.quick else 3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
