"""Hundreds of mutated rig files through the real `animotion lint --rig` and
`animotion run --rig ... --duration 0.2` (the sim driver): never a traceback,
never an internal error; a refusal is a located E5xx diagnostic or a one-line
error. The counts are printed and asserted."""
from __future__ import annotations

import io
import random
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from animotion.cli import cli
from animotion.cli.common import run_guarded

ROOT = Path(__file__).parent.parent
EXAMPLES = sorted((ROOT / "examples/rigs").glob("*.toml"))
NASTY = ["inf", "-inf", "nan", "1e308", "-1e308", "9223372036854775807", "-9223372036854775808",
         "99999999999999999999999", "0", "-1", "0.0", "-0.0", "1.5", "0.2", "-0.2", "1e-9", "4", "255", "16384",
         "[1, 2]", "[]", "{ a = 1 }", '"x"', '""', "true", "false", "1979-05-27", '"loop://"', '"/dev/null"',
         '"sim"', '"maestro"', '"dynamixel"', '"relative"', '"absolute"', '"mini12"', '"micro6"', "2.0", "-200",
         "6000", "1000000000", '"\\u0000"']
KEYS = ["driver", "port", "baud", "model", "reply_timeout", "watchdog", "sim_tau", "log", "channel", "kind", "min",
        "max", "invert", "max_speed", "max_accel", "lo", "hi", "bogus"]
KV = re.compile(r"^(\s*[A-Za-z_.\"]+\s*=\s*)(\S[^#]*?)(\s*(#.*)?)$")
LOCATED = re.compile(r"^\S+:\d+:\d+: (error|warning)\[[EW]\d+\]", re.M)


def mutate(text: str, rnd: random.Random) -> str:
    lines = text.split("\n")
    for _ in range(rnd.randint(1, 3)):
        op = rnd.random()
        i = rnd.randrange(len(lines))
        if op < 0.6:  # a value replaced
            kv = [k for k, ln in enumerate(lines) if KV.match(ln)]
            k = rnd.choice(kv)
            m = KV.match(lines[k])
            lines[k] = m.group(1) + rnd.choice(NASTY) + m.group(3)
        elif op < 0.7:
            del lines[i]
        elif op < 0.75:
            lines.insert(i, lines[i])
        elif op < 0.9:  # a key where it may or may not belong
            lines.insert(i, f"{rnd.choice(KEYS)} = {rnd.choice(NASTY)}")
        elif op < 0.95:
            heads = [k for k, ln in enumerate(lines) if ln.startswith("[dof.")] or [0]
            k = rnd.choice(heads)
            lines[k] = rnd.choice(["[dof]", "[[dof.NECK]]", "[dof.NECK]", "[dof.TAIL]", "[dof.NECK.x]", "[ dof . \"NECK\" ]"])
        else:
            lines[i] = lines[i][: rnd.randrange(len(lines[i]) + 1)] + rnd.choice(["\x00", "\udcff", "=", "[", '"', "\\"])
        if not lines:
            lines = [""]
    return "\n".join(lines)


def write(path: Path, text: str) -> None:
    path.write_bytes(text.encode("utf-8", "surrogateescape"))  # \udcff: a byte that is not UTF-8


def invoke(argv: list[str]) -> tuple[int, str]:
    """The real command line, in this process: run_guarded around the click group."""
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = run_guarded(cli, argv)
    return rc, out.getvalue() + err.getvalue()


def check(rc: int, output: str, what: str) -> None:
    assert "Traceback" not in output and "internal error" not in output, (what, output[-2000:])
    assert rc in (0, 1, 2), (what, rc, output[-2000:])
    if rc == 1:  # a refusal says where, or is one clear line
        assert LOCATED.search(output) or "animotion: error:" in output, (what, output[-2000:])


def mutants(n: int, seed: int, sim_only: bool):
    rnd = random.Random(seed)
    for k in range(n):
        base = rnd.choice(EXAMPLES).read_text()
        if sim_only:
            base = re.sub(r'^driver = "\w+"', 'driver = "sim"', base, flags=re.M)
            base = re.sub(r"^port = .*$", "", base, flags=re.M)
        yield k, mutate(base, rnd)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a mutant's `log = "x"` must not litter the repository
    # the pet's robot block (the rigs' DOFs) with one small behaviour: quick to compile
    robot = re.search(r"^robot pet \{.*?^\}", (ROOT / "library/pet.act").read_text(), re.M | re.S).group(0)
    robot = re.sub(r"^\s*idle .*$", "", robot, flags=re.M)  # its idle behaviour is not in this small program
    (tmp_path / "pet.act").write_text(robot + """
action WIGGLE { (NECK, 0.4, 0.6, rsin) (LEFTWHEEL, -0.3, 0.3, rsin) (RIGHTWHEEL, -0.3, 0.3, rsin) }
behaviour HAPPY { [WIGGLE, 1.0] }
""")
    assert invoke(["compile", "pet.act", "-o", "pet.plan"])[0] == 0
    return tmp_path


def test_mutated_rigs_through_lint(in_tmp):
    counts = {"clean": 0, "refused": 0, "usage": 0}
    for k, text in mutants(400, 20261216, sim_only=False):
        rig = in_tmp / f"m{k}.toml"
        write(rig, text)
        rc, output = invoke(["lint", "pet.act", "--rig", str(rig)])
        check(rc, output, f"lint mutant {k}:\n{text}")
        counts[{0: "clean", 1: "refused", 2: "usage"}[rc]] += 1
    print(f"\nrig fuzz, lint --rig: {sum(counts.values())} mutants: {counts}, tracebacks 0")
    assert sum(counts.values()) == 400 and counts["clean"] >= 20 and counts["refused"] >= 100


def test_mutated_rigs_through_run_on_the_sim_driver(in_tmp):
    counts = {"ran": 0, "refused": 0, "usage": 0}
    for k, text in mutants(150, 1216, sim_only=True):
        rig = in_tmp / f"m{k}.toml"
        write(rig, text)
        rc, output = invoke(["run", "pet.plan", "--behaviour", "HAPPY", "--rig", str(rig), "--duration", "0.2"])
        check(rc, output, f"run mutant {k}:\n{text}")
        if rc == 0:
            assert "done:" in output and "wheels stopped" in output, output
        counts[{0: "ran", 1: "refused", 2: "usage"}[rc]] += 1
    print(f"\nrig fuzz, run --rig (sim): {sum(counts.values())} mutants: {counts}, tracebacks 0")
    assert sum(counts.values()) == 150 and counts["ran"] >= 10 and counts["refused"] >= 50
