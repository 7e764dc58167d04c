"""What the language server shows, from `animotion.lsp.analysis` directly (no pygls needed):
completion by context, hover's measured ranges against the runtime, the outline, and
definitions across an import."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from animotion.compiler import compile_file
from animotion.library import path_of
from animotion.lsp.analysis import analyse
from animotion.runtime.programs import Programs

PET = Path(path_of("pet.act"))


def complete(prefix: str, path: str = "mine.act") -> set[str]:
    text = 'import "pet.act"\n' + prefix
    lines = text.split("\n")
    return {c.label for c in analyse(text, str(PET.parent / path)).complete(len(lines), len(lines[-1]) + 1)}


def test_completion_offers_what_fits_there():
    assert {"action", "behaviour", "scene"} <= complete("")
    assert "HAPPY FACE" in complete("behaviour X { [")
    assert "HAPPY" not in complete("behaviour X { [")
    scene = complete("scene s {\n    at 1 s ")
    assert {"HAPPY", "release", "look", "stop"} <= scene and "NECK" not in scene
    assert "SLEEPY" in complete("scene s {\n    at 1 s release ")
    assert "LUGUBRIOUS" in complete("behaviour X filter ")
    assert "face" in complete("behaviour X group ")
    assert {"absolute", "relative"} == complete("robot r {\n    dof ARM ")
    assert {"rest", "range"} <= complete("robot r {\n    dof ARM absolute ")
    assert {"BREATH", "NOISE1", "smoothstep", "gaze.x"} <= complete("function F = 0.5 * ")


def test_hovered_function_range_is_what_the_runtime_computes():
    text = PET.read_text(encoding="utf-8")
    a = analyse(text, str(PET))
    lo, hi = a.function_range("BREATH")
    # by hand: 0.8 rsin(t / 3) + 0.2 NOISE1 lies in [0, 1], and its swell spans most of it
    assert 0.0 <= lo < 0.1 and 0.9 < hi <= 1.0
    # and the library's BREATHE maps BACK with it: its func program is BREATH itself
    plan = compile_file(str(PET)).plan
    p = int(plan.action_func[plan.action_names.index("BREATHE"), plan.dof_names.index("BACK")])
    tau = np.arange(0.0, 256.0, 1.0 / 32.0)
    v = Programs(plan).run(p, tau, np.broadcast_to(plan.input_default, (len(tau), len(plan.input_default))))
    assert (lo, hi) == (float(v.min()), float(v.max()))


def test_outline_and_definition_across_an_import(tmp_path):
    mine = tmp_path / "mine.act"
    text = 'import "pet.act"\naction W { (NECK, 0.5, 0.6, BREATH) }\nbehaviour J { [W, 1.0] }\n'
    a = analyse(text, str(mine))
    assert [(s.name, s.kind) for s in a.symbols()] == [('import "pet.act"', "import"), ("W", "action"), ("J", "behaviour")]
    span = a.definition(2, text.split("\n")[1].index("BREATH") + 1)
    assert Path(span.path).resolve() == PET.resolve()
    assert PET.read_text(encoding="utf-8").split("\n")[span.line - 1].startswith("function BREATH")
    span = a.definition(1, 3)  # on the import: the imported file
    assert Path(span.path).resolve() == PET.resolve()
    refs = a.references(2, text.split("\n")[1].index("NECK") + 1)
    assert len(refs) > 5 and any(Path(s.path).resolve() == PET.resolve() for s in refs)
