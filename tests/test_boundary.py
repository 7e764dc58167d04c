"""The one-way flow dsl → compiler → runtime: the runtime works without lark."""
from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from animotion.compiler import compile_source

from conftest import PAPER

BLOCK_LARK = textwrap.dedent(
    """
    import sys

    class BlockLark:
        def find_spec(self, name, path=None, target=None):
            if name == "lark" or name.startswith("lark."):
                raise ImportError("lark is blocked in this test")
            return None

    sys.meta_path.insert(0, BlockLark())
    """
)


@pytest.fixture
def saved(tmp_path):
    """The paper's example, compiled and saved as a plan file."""
    plan = compile_source(PAPER, "paper.act").plan
    path = tmp_path / "paper.plan"
    plan.save(path)
    return plan, path


def run_blocked(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK_LARK + textwrap.dedent(code)], capture_output=True, text=True)


def test_runtime_loads_a_plan_without_lark(saved):
    plan, path = saved
    proc = run_blocked(
        f"""
        import animotion.runtime.plan, animotion.runtime.ops
        plan = animotion.runtime.plan.Plan.load({str(path)!r})
        assert plan.dof_names[0] == "EYEBROW" and plan.n_actions == 8
        assert "lark" not in sys.modules and "animotion.dsl" not in sys.modules
        assert not any(m.startswith("animotion.compiler") for m in sys.modules)
        print(plan.dump() == {plan.dump()!r})
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "True"


def test_the_front_end_parses_and_compiles_without_the_lark_package():
    # the committed tables are loaded by the committed standalone runtime (grammar/lark_standalone.py):
    # only building the grammar (a test, `python -m animotion.grammar.tables`) needs lark itself
    proc = run_blocked(
        """
        from animotion.compiler import compile_source
        from animotion.dsl import parse
        module, diags = parse("robot r { dof A absolute }")
        assert diags == [] and module.body, diags
        _, diags = parse("robot r { dof A absolute ")
        assert [d.code for d in diags] == ["E103"] and "expected `}`" in diags[0].message, diags  # a syntax error, located
        plan = compile_source("robot r { dof A absolute }\\naction M { (A, 0.2, 0.8, rsin) }\\nbehaviour B { [M, 1] }", "x.act").plan
        assert plan is not None and plan.n_actions == 1
        print(sorted(m for m in sys.modules if m == "lark" or m.startswith(("lark.", "interegular"))))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_runtime_renders_and_motor_layer_imports_without_lark(saved):
    plan, path = saved
    proc = run_blocked(
        f"""
        import numpy as np
        from animotion.runtime.plan import Plan
        from animotion.runtime.engine import Runtime, render
        import animotion.runtime.motor.process, animotion.runtime.motor.drivers.sim
        plan = Plan.load({str(path)!r})
        r = render(plan, behaviour=plan.behaviour_names[0], duration=2.0, rate=30.0)
        rt = Runtime(plan, rate=30.0, behaviour=plan.behaviour_names[0])
        s = np.array([rt.step() for _ in range(60)])
        assert np.allclose(s, r.values, atol=1e-9) and np.all(np.isfinite(s))
        assert "lark" not in sys.modules and "animotion.dsl" not in sys.modules
        assert not any(m.startswith("animotion.compiler") for m in sys.modules)
        print("ran", len(r.times))
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ran 60"


def test_the_cli_renders_and_runs_a_plan_file_without_lark(saved, tmp_path):
    """A robot's computer needs numpy, scipy, pyserial and click — not the parser."""
    plan, path = saved
    out = tmp_path / "paper.csv"
    behaviour = plan.behaviour_names[0]
    proc = run_blocked(
        f"""
        from animotion.cli.common import run_guarded
        from animotion.cli import cli
        rc1 = run_guarded(cli, ["render", {str(path)!r}, "--behaviour", {behaviour!r}, "--duration", "1", "--rate", "10", "-o", {str(out)!r}])
        rc2 = run_guarded(cli, ["run", {str(path)!r}, "--behaviour", {behaviour!r}, "--duration", "0.5"])
        assert "lark" not in sys.modules and not any(m.startswith("animotion.compiler") for m in sys.modules)
        print("rc", rc1, rc2)
        """
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "rc 0 0"
    assert out.read_text().splitlines()[0].startswith("t,EYEBROW")
