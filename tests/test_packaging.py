"""The package as a user installs it (`pip install .`, not editable): every
module, the grammar, the library and the preview's static files must ship, and
nothing may lean on an import that only the editable install happens to make."""
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).parent.parent


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    r = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(ROOT)],
        capture_output=True, text=True, timeout=300,
    )
    if r.returncode != 0:
        pytest.fail(f"pip install . failed:\n{r.stdout}\n{r.stderr}")
    return target


def run_installed(target: Path, code: str) -> subprocess.CompletedProcess:
    # -S: no site module, so no .pth files and no editable-install finder; the
    # installed copy first, then the dependencies' site-packages (without its .pth)
    paths = [str(target), sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]]
    prelude = f"import sys; sys.path[:0] = {paths!r}\n"
    return subprocess.run([sys.executable, "-S", "-c", prelude + code], capture_output=True, text=True, timeout=120, cwd=target)


def test_installed_cli_lints_compiles_and_renders(installed, tmp_path):
    out = tmp_path / "pet.csv"
    r = run_installed(installed, f"""
import animotion, animotion.cli
assert animotion.__file__.startswith({str(installed)!r}), animotion.__file__
from animotion.cli.common import run_guarded
from animotion.cli import cli
assert run_guarded(cli, ["lint", "pet.act", "lamp.act"]) == 0
assert run_guarded(cli, ["render", "pet.act", "--scene", "demo", "--duration", "1", "--rate", "10", "-o", {str(out)!r}]) == 0
from importlib import resources
assert resources.files("animotion.preview").joinpath("static/index.html").is_file()
assert resources.files("animotion.grammar").joinpath("act.lark").is_file()
import pkgutil, animotion.compiler.rules as rules
assert {{"unused_action", "motion", "coupling"}} <= {{m.name for m in pkgutil.iter_modules(rules.__path__)}}
print("ok")
""")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok"
    assert out.read_text().splitlines()[0].startswith("t,EYEBROW,EYELID")


def test_installed_exporter_ships_its_c_runtime(installed, tmp_path):
    r = run_installed(installed, f"""
from animotion.cli.common import run_guarded
from animotion.cli import cli
rc = run_guarded(cli, ["export", "lamp.act", "--target", "c", "-o", {str(tmp_path)!r}])
print("rc", rc)
""")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[-1] == "0", r.stdout + r.stderr
    assert "anim_step" in (tmp_path / "anim.c").read_text()
