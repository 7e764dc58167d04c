"""Which modules a command's start loads: the heavy ones only on the paths that use them.

Each case runs the real `animotion` entry point in a fresh interpreter and
records `sys.modules` as the process exits.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from animotion.compiler import compile_source

from conftest import PAPER

ROOT = Path(__file__).resolve().parent.parent

RECORD = textwrap.dedent(
    """
    import atexit, sys
    out, argv = sys.argv[1], sys.argv[2:]
    atexit.register(lambda: open(out, "w").write("\\n".join(sorted(sys.modules))))  # no json: lint must not need it
    sys.argv = ["animotion", *argv]
    from animotion.cli import main
    main()
    """
)


def modules_loaded(tmp_path: Path, *argv: str) -> tuple[set[str], subprocess.CompletedProcess]:
    """The modules the command loaded — less those this interpreter loads at every start
    (a site-packages `.pth` file of the machine's, e.g. a CA bundle's, may import zipfile)."""
    record = tmp_path / "modules.txt"
    proc = subprocess.run([sys.executable, "-c", RECORD, str(record), *argv], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    return set(record.read_text().splitlines()) - at_start(tmp_path), proc


def at_start(tmp_path: Path) -> set[str]:
    out = subprocess.run([sys.executable, "-c", "import json, sys; print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path, check=True).stdout
    return set(json.loads(out)) - {"json", "json.decoder", "json.scanner", "json.encoder", "_json"}


def family(modules: set[str], top: str) -> list[str]:
    return sorted(m for m in modules if m == top or m.startswith(top + "."))


@pytest.fixture
def plan_file(tmp_path):
    path = tmp_path / "robot.plan"
    compile_source(PAPER, "paper.act").plan.save(path)
    return path


def test_help_loads_neither_numpy_nor_the_compiler(tmp_path):
    mods, proc = modules_loaded(tmp_path, "--help")
    assert proc.returncode == 0, proc.stderr
    assert "Commands:" in proc.stdout and "demo" in proc.stdout and "run" in proc.stdout
    for heavy in ("numpy", "scipy", "matplotlib", "lark", "serial", "animotion.compiler", "animotion.dsl",
                  "animotion.runtime", "animotion.grammar"):
        assert family(mods, heavy) == [], f"`animotion --help` imported {heavy}"
    # it imports every command's module for its summary: what one command needs is imported where it runs
    for needed_by_one in ("difflib", "signal", "logging"):  # fmt --check, preview, the parser
        assert needed_by_one not in mods, f"`animotion --help` imported {needed_by_one}"


def test_running_a_plan_loads_no_parser_no_scipy_no_matplotlib(tmp_path, plan_file):
    mods, proc = modules_loaded(tmp_path, "run", str(plan_file), "--behaviour", "HAPPY", "--duration", "0.3")
    assert proc.returncode == 0, proc.stderr
    assert "running HAPPY on sim" in proc.stdout
    assert "numpy" in mods and "animotion.runtime.motor.process" in mods  # it did run
    for heavy in ("lark", "interegular", "scipy", "matplotlib", "animotion.compiler", "animotion.dsl",
                  "animotion.grammar"):
        assert family(mods, heavy) == [], f"`animotion run robot.plan` imported {heavy}"


def test_a_runtimes_first_frames_load_no_masked_arrays(tmp_path):
    # np.unique (and np.percentile, which the motor's statistics use once a second) import numpy.ma:
    # ~30 ms of CPU, which before the first frame was part of a show robot's rejoin
    from animotion.compiler import build

    build("pet.act").plan.save(tmp_path / "pet.plan")  # inhibitions and filters: every path of a frame
    code = textwrap.dedent(
        """
        import sys
        from animotion.runtime.engine import Runtime
        from animotion.runtime.plan import Plan
        for rate in (30.0, 100.0):
            rt = Runtime(Plan.load(sys.argv[1]), rate=rate, seed=1, behaviour="HAPPY", idle=True)
            rt.catch_up(int(5 * rate))
            for _ in range(100):
                rt.step()
        print("numpy.ma" in sys.modules, "numpy" in sys.modules)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "pet.plan")], capture_output=True, text=True,
                          timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "True"]


def test_lint_loads_no_plotting_and_no_serial(tmp_path):
    mods, proc = modules_loaded(tmp_path, "lint", str(ROOT / "library" / "pet.act"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    # a file without syntax errors is parsed by the lean parser from its tables: neither Lark's
    # runtime nor its tables are loaded (nor the lark package, nor interegular, the grammar
    # build's collision check)
    assert "animotion.grammar.act_lean" in mods
    for lark_part in ("animotion.grammar.lark_standalone", "animotion.grammar.act_tables", "animotion.dsl.messages"):
        assert lark_part not in mods, f"a clean lint loaded {lark_part}"
    for heavy in ("matplotlib", "scipy", "serial", "animotion.runtime.motor", "lark", "interegular", "tomllib"):
        assert family(mods, heavy) == [], f"`animotion lint` imported {heavy}"
    # what only writing a file, reading a plan or building the grammar needs (~20 ms of imports)
    # (logging: Lark's runtime sets up its logger at its first use, which a parse never reaches;
    # json, zlib and the plan file's checks: lint lowers to a Plan but neither reads nor writes
    # one, nor a command)
    for needed_elsewhere in ("secrets", "hashlib", "zipfile", "tempfile", "importlib.resources", "signal", "pprint",
                             "logging", "json", "zlib", "animotion.runtime.plan_check"):
        assert needed_elsewhere not in mods, f"`animotion lint` imported {needed_elsewhere}"


def test_a_syntax_error_is_reported_through_larks_runtime(tmp_path):
    bad = tmp_path / "bad.act"
    bad.write_text("robot r {\n  dof A absolute\n  dof B 12\n}\n")
    mods, proc = modules_loaded(tmp_path, "lint", str(bad))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "bad.act:3:" in proc.stdout + proc.stderr  # located at the bad word's line
    assert {"animotion.grammar.lark_standalone", "animotion.grammar.act_tables", "animotion.dsl.messages"} <= mods
    assert family(mods, "lark") == [] and family(mods, "interegular") == []


def test_a_strict_build_after_a_parse_still_checks_collisions():
    # parsing imports neither lark nor interegular (the standalone runtime loads the tables); a
    # strict build in the same process imports both, so two terminals that can match the same
    # text are still caught
    code = textwrap.dedent(
        """
        import sys
        from animotion.dsl import parse
        parse("robot r { dof A }")
        assert "interegular" not in sys.modules and "lark" not in sys.modules
        from animotion.grammar import tables
        try:
            tables.build_strict('start: A | B\\nA: /a+/\\nB: /a+b?/\\n')
        except Exception as e:
            print("caught", e)
        """
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Collision between Terminals" in proc.stdout, proc.stdout


@pytest.mark.parametrize("command", ["lint", "render"])
@pytest.mark.parametrize("given, expected", [(None, "1"), ("2", "2")])
def test_every_command_asks_for_one_blas_thread_unless_the_user_chose(tmp_path, command, given, expected):
    # OpenBLAS reads this as numpy loads; its idle worker threads were ~110 ms of CPU at every
    # start, on the core a motor process or another robot needs: the process has no other threads
    code = textwrap.dedent(
        """
        import atexit, os, sys
        atexit.register(lambda: print("BLAS", os.environ.get("OPENBLAS_NUM_THREADS"),
                                      "threads", len(os.listdir("/proc/self/task"))))
        sys.argv = ["animotion", *sys.argv[1:]]
        from animotion.cli import main
        main()
        """
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    pet = str(ROOT / "library" / "pet.act")
    argv = ["lint", pet] if command == "lint" else ["render", pet, "--behaviour", "CALM", "--duration", "2", "-o", str(tmp_path / "x.npz")]
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120, env=env,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    blas, threads = proc.stdout.split("BLAS ")[-1].split(" threads ")
    assert blas == expected
    if sys.platform.startswith("linux"):
        assert int(threads) == int(expected)  # the main thread and OpenBLAS' workers beside it


def test_a_lint_process_runs_the_cyclic_collector_less_often(tmp_path):
    # its objects live to its end and are acyclic: the collector's walks over them were ~8% of a compile
    code = textwrap.dedent(
        """
        import atexit, gc, sys
        atexit.register(lambda: print("GC", gc.get_threshold()[0]))
        sys.argv = ["animotion", "lint", sys.argv[1]]
        from animotion.cli import main
        main()
        """
    )
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT / "library" / "pet.act")], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().endswith("GC 10000")


@pytest.mark.parametrize("argv, env, hurried", [
    (["run", "robot.plan", "--join", "r1@band"], "1", True),
    (["run", "robot.plan", "--join=r1@band"], None, True),
    (["run", "robot.plan", "--join", "r1@band"], "0", False),  # ANIMOTION_JOIN_HURRY=0 leaves it
    (["run", "robot.plan", "--behaviour", "HAPPY"], None, False),  # not a show's robot
])
def test_a_joining_robot_hurries_from_the_clis_first_line(tmp_path, argv, env, hurried):
    # a rejoin is CPU-bound: the hurry (realtime.hurry, defer_collection) starts before click, numpy or the runtime load, and
    # the run command takes it over (its undo, at the first show frame); a run that does not join has none
    code = textwrap.dedent(
        """
        import gc, os, sys
        nice = lambda: os.getpriority(os.PRIO_PROCESS, 0)
        at_import = {}

        class Watch:  # the niceness as each heavy module starts loading
            def find_spec(self, name, path=None, target=None):
                if name in ("click", "numpy") and name not in at_import:
                    at_import[name] = nice()

        sys.meta_path.insert(0, Watch())
        base = nice()
        sys.argv = ["animotion", *sys.argv[1:]]
        import animotion.cli as cli
        import numpy  # noqa: F401  (what the run command's imports come to next)
        undo = cli.run_hurry(any(a.startswith("--join") for a in sys.argv))
        during = nice()
        collecting = gc.isenabled()
        if undo is not None:
            undo()
        print(base, at_import["click"], at_import["numpy"], during, nice(), undo is not None,
              collecting, gc.isenabled(), gc.get_freeze_count() > 0)
        """
    )
    environ = {k: v for k, v in os.environ.items() if k != "ANIMOTION_JOIN_HURRY"}
    if env is not None:
        environ["ANIMOTION_JOIN_HURRY"] = env
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=60, env=environ,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    base, at_click, at_numpy, during, after, has_undo, collecting, collects, frozen = proc.stdout.split()
    base, at_click, at_numpy, during, after = map(int, (base, at_click, at_numpy, during, after))
    assert after == base and collects == "True"  # put back by the undo (or never changed)
    if not hurried:
        assert (at_click, at_numpy, during, has_undo, collecting) == (base, base, base, "False", "True")
        return
    # no cyclic collection in the start-up; after it, the start's objects frozen (later collections
    # walk only the frame loop's), without a collection then
    assert collecting == "False" and frozen == "True"
    if at_click == base:
        pytest.skip("lowering the niceness is not permitted here (no CAP_SYS_NICE, RLIMIT_NICE)")
    assert at_click == at_numpy == during == base - 5 and has_undo == "True"
