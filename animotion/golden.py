"""Golden-output tests: small case files beside the output they must produce.

After Black's ``tests/data/cases``: a case is a file, its expected output sits
next to it, one command (``animotion test --update``) regenerates them, and a
person reads every regenerated file before it is committed.

Three suites, told apart by the folder a case lives in::

    render/<name>.case.toml   ->  render/<name>.csv        a rendered trace
    lint/<name>.act           ->  lint/<name>.lint.txt     `animotion lint` output
    plan/<name>.act           ->  plan/<name>.plan.txt     `animotion compile --dump`

A lint or plan case may also be a ``<name>.case.toml`` whose ``source`` names
the program (for files that live elsewhere, such as the library). A render
case looks like this::

    source = "pet.act"      # relative to the case file, else a library name
    scene = "demo"          # or: behaviour = "HAPPY"
    duration = 10           # seconds
    rate = 30               # frames per second
    seed = 0                # optional (default 0)
    filter = "NERVOUS"      # optional global filter
    tolerance = 1e-6        # optional: largest allowed |expected - got|

Traces are compared number by number with the tolerance; a failure says which
DOF, at which time, what was expected, what came out and how far off it is.
"""
from __future__ import annotations

import csv
import difflib
import io
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from animotion.diagnostics import AnimotionError, Diagnostic, SourceError, format_text
from animotion.files import check_output, write_atomic

SUITES = ("render", "lint", "plan")
DEFAULT_TOLERANCE = 1e-6
CSV_DECIMALS = 8  # 1e-8 rounding keeps far inside the default tolerance
RENDER_KEYS = {"source", "scene", "behaviour", "behavior", "duration", "rate", "seed", "filter", "tolerance", "description"}


class CaseError(AnimotionError):
    """A case file is malformed (missing key, unknown suite, bad TOML)."""


@dataclass(frozen=True)
class Case:
    """One golden case: where it is, which suite, and where its expected output goes."""

    path: Path  # the case file (.case.toml or .act)
    suite: str  # "render" | "lint" | "plan"
    expected: Path  # the expected-output file beside it

    @property
    def name(self) -> str:
        stem = self.path.name.removesuffix(".case.toml").removesuffix(".act")
        return f"{self.suite}/{stem}"


@dataclass
class Outcome:
    case: Case
    ok: bool
    report: str = ""  # what went wrong, readable (empty when ok)
    updated: bool = False


# ---------------------------------------------------------------- discovery


def _suite_of(path: Path) -> str | None:
    for part in reversed(path.parent.parts):
        if part in SUITES:
            return part
    return None


def _expected_for(path: Path, suite: str) -> Path:
    stem = path.name.removesuffix(".case.toml").removesuffix(".act")
    ext = {"render": ".csv", "lint": ".lint.txt", "plan": ".plan.txt"}[suite]
    return path.with_name(stem + ext)


def case_for(path: Path) -> Case:
    """The case a file defines; the suite comes from its folder (render/, lint/, plan/)."""
    suite = _suite_of(path)
    if suite is None:
        raise CaseError(f"{path}: a golden case must sit in a folder named one of {', '.join(SUITES)}")
    if suite == "render" and not path.name.endswith(".case.toml"):
        raise CaseError(f"{path}: render cases are <name>.case.toml files")
    if not (path.name.endswith(".case.toml") or path.name.endswith(".act")):
        raise CaseError(f"{path}: a case is a .case.toml or .act file")
    return Case(path, suite, _expected_for(path, suite))


def discover(paths: Sequence[str | Path]) -> list[Case]:
    """Cases under each path (a folder is searched recursively; a file is one case)."""
    cases: list[Case] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            for suite in SUITES:
                folders = [p] if p.name == suite else sorted(p.rglob(suite))
                for folder in folders:
                    if not folder.is_dir():
                        continue
                    for f in sorted(folder.iterdir()):
                        if f.name.endswith(".case.toml") or (suite != "render" and f.suffix == ".act"):
                            cases.append(case_for(f))
        elif p.is_file():
            cases.append(case_for(p))
        else:
            raise CaseError(f"{p}: no such file or folder")
    seen: set[Path] = set()
    unique = []
    for c in cases:
        if c.path.resolve() not in seen:
            seen.add(c.path.resolve())
            unique.append(c)
    return unique


# ---------------------------------------------------------------- producing outputs


def _read_toml(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise CaseError(f"{path}: cannot read case: {e}") from None


def resolve_source(case_path: Path, source: str) -> str:
    """A case's `source`: relative to the case file when it exists there, else as given (library name)."""
    local = case_path.parent / source
    return str(local) if local.exists() else source


def _source_of(case: Case) -> str:
    if case.path.suffix == ".act":
        return str(case.path)
    spec = _read_toml(case.path)
    if "source" not in spec:
        raise CaseError(f"{case.path}: missing `source`")
    return resolve_source(case.path, str(spec["source"]))


def _relocate(d: Diagnostic, base: Path) -> Diagnostic:
    """The diagnostic with paths relative to the case folder (goldens must not depend on cwd)."""

    def rel(path: str) -> str:
        if path.startswith("<"):
            return path
        p = Path(path)
        try:
            return os.path.relpath(p, base) if p.is_absolute() or p.exists() else path
        except ValueError:
            return path

    span = d.span.replace(path=rel(d.span.path))
    related = tuple(r.replace(span=r.span.replace(path=rel(r.span.path))) for r in d.related)
    return d.replace(span=span, related=related)


def lint_text(source: str, base: Path) -> str:
    """What `animotion lint` prints for `source`, with paths relative to `base`."""
    from animotion.compiler import lint_paths

    diags, sources = lint_paths((source,))
    moved = [_relocate(d, base) for d in diags]
    moved_sources = {_relocate_path(p, base): text for p, text in sources.items()}
    return format_text(moved, moved_sources)


def _relocate_path(path: str, base: Path) -> str:
    if path.startswith("<"):
        return path
    try:
        return os.path.relpath(path, base)
    except ValueError:
        return path


def plan_text(source: str) -> str:
    from animotion.compiler import build

    return build(source).plan.dump()


@dataclass
class RenderSpec:
    source: str
    scene: str | None
    behaviour: str | None
    duration: float
    rate: float
    seed: int = 0
    filter: str | None = None
    tolerance: float = DEFAULT_TOLERANCE


def render_spec(case: Case) -> RenderSpec:
    spec = _read_toml(case.path)
    unknown = set(spec) - RENDER_KEYS
    if unknown:
        raise CaseError(f"{case.path}: unknown key(s) {', '.join(sorted(unknown))}")
    for key in ("source", "duration", "rate"):
        if key not in spec:
            raise CaseError(f"{case.path}: missing `{key}`")
    behaviour = spec.get("behaviour", spec.get("behavior"))
    scene = spec.get("scene")
    if (scene is None) == (behaviour is None):
        raise CaseError(f"{case.path}: give exactly one of `scene` or `behaviour`")
    try:
        return RenderSpec(
            source=resolve_source(case.path, str(spec["source"])),
            scene=scene,
            behaviour=behaviour,
            duration=float(spec["duration"]),
            rate=float(spec["rate"]),
            seed=int(spec.get("seed", 0)),
            filter=spec.get("filter"),
            tolerance=float(spec.get("tolerance", DEFAULT_TOLERANCE)),
        )
    except (TypeError, ValueError) as e:
        raise CaseError(f"{case.path}: {e}") from None


@dataclass
class Trace:
    """A rendered trace: times [N] and values [N, D] under named columns."""

    names: list[str]
    times: np.ndarray
    values: np.ndarray = field(repr=False)

    def to_csv(self) -> str:
        out = io.StringIO()
        out.write(",".join(["t", *self.names]) + "\n")
        fmt = f"{{:.{CSV_DECIMALS}f}}"
        for t, row in zip(self.times, self.values):
            out.write(f"{t:.6f}," + ",".join(fmt.format(v + 0.0) for v in row) + "\n")
        return out.getvalue()

    @staticmethod
    def from_csv(text: str, where: str = "<csv>") -> "Trace":
        rows = list(csv.reader(io.StringIO(text)))
        if not rows or not rows[0] or rows[0][0] != "t":
            raise CaseError(f"{where}: not a trace (the header must start with `t`)")
        names = rows[0][1:]
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=np.float64)
        except ValueError as e:
            raise CaseError(f"{where}: {e}") from None
        data = data.reshape(-1, len(names) + 1)
        return Trace(names, data[:, 0], data[:, 1:])


def render_trace(spec: RenderSpec) -> Trace:
    from animotion.compiler import build
    from animotion.runtime.engine import render

    plan = build(spec.source).plan
    r = render(
        plan, scene=spec.scene, behaviour=spec.behaviour, duration=spec.duration, rate=spec.rate, seed=spec.seed, filter=spec.filter
    )
    return Trace(list(plan.dof_names), np.asarray(r.times), np.asarray(r.values))


# ---------------------------------------------------------------- comparing


def compare_traces(expected: Trace, got: Trace, tolerance: float, *, max_lines: int = 12) -> str:
    """Empty when the traces agree within `tolerance`; otherwise a readable report."""
    problems: list[str] = []
    if expected.names != got.names:
        problems.append(f"  columns differ: expected {', '.join(expected.names)}; got {', '.join(got.names)}")
        return "\n".join(problems)
    if len(expected.times) != len(got.times):
        problems.append(
            f"  frame count differs: expected {len(expected.times)}, got {len(got.times)}"
            " (did the case's duration or rate change?)"
        )
        return "\n".join(problems)
    dt = np.abs(expected.times - got.times)
    if len(dt) and dt.max() > 1e-6:
        i = int(np.argmax(dt))
        return f"  time column differs at frame {i}: expected t={expected.times[i]:.6f}, got t={got.times[i]:.6f}"
    diff = np.abs(expected.values - got.values)
    bad_nan = np.isnan(got.values) != np.isnan(expected.values)
    diff = np.where(bad_nan, np.inf, np.nan_to_num(diff, nan=0.0))
    over = diff > tolerance
    if not over.any():
        return ""
    cols = np.flatnonzero(over.any(axis=0))
    cols = sorted(cols, key=lambda j: -float(diff[:, j].max()))
    lines = [
        f"  {len(cols)} of {len(got.names)} DOFs differ by more than {tolerance:g}"
        f" ({int(over.sum())} values in {len(got.times)} frames); worst first:"
    ]
    width = max(len(got.names[j]) for j in cols)
    for j in cols[:max_lines]:
        frames = np.flatnonzero(over[:, j])
        worst = int(frames[np.argmax(diff[frames, j])])
        first = int(frames[0])
        lines.append(
            f"    {got.names[j]:<{width}}  worst at t={got.times[worst]:.3f} s (frame {worst}):"
            f" expected {expected.values[worst, j]:.6f}, got {got.values[worst, j]:.6f},"
            f" off by {diff[worst, j]:.3g}"
        )
        lines.append(
            f"    {'':<{width}}  first at t={got.times[first]:.3f} s (frame {first}):"
            f" expected {expected.values[first, j]:.6f}, got {got.values[first, j]:.6f};"
            f" {len(frames)} frames off"
        )
    if len(cols) > max_lines:
        lines.append(f"    ... and {len(cols) - max_lines} more")
    return "\n".join(lines)


def compare_text(expected: str, got: str, name: str, *, max_lines: int = 60) -> str:
    if expected == got:
        return ""
    diff = list(difflib.unified_diff(expected.splitlines(), got.splitlines(), f"expected {name}", f"got {name}", lineterm="", n=2))
    if len(diff) > max_lines:
        diff = diff[:max_lines] + [f"... ({len(diff) - max_lines} more diff lines)"]
    return "\n".join("  " + line for line in diff)


# ---------------------------------------------------------------- running


def produce(case: Case) -> str:
    """The output the case's program produces now (the text its expected file should hold)."""
    if case.suite == "render":
        return render_trace(render_spec(case)).to_csv()
    source = _source_of(case)
    if case.suite == "lint":
        return lint_text(source, case.path.parent)
    return plan_text(source)


def run_case(case: Case, *, update: bool = False) -> Outcome:
    """Run one case: compare with its expected file, or (update) rewrite it.

    OutputError when (update) the expected file may not or cannot be written."""
    try:
        got = produce(case)
    except SourceError as e:
        return Outcome(case, False, "  the program does not compile:\n" + _indent(e.render()))
    except AnimotionError as e:
        return Outcome(case, False, f"  {e}")
    if update:
        check_output(case.expected)  # a regular file or nothing, never read or written through a link
        old = case.expected.read_text(encoding="utf-8") if case.expected.exists() else None
        if old != got:
            write_atomic(case.expected, got)
            return Outcome(case, True, updated=True)
        return Outcome(case, True)
    if not case.expected.exists():
        return Outcome(case, False, f"  no expected output {case.expected} yet: run `animotion test --update {case.path}` and review it")
    if not case.expected.is_file():  # a FIFO would hang the read
        return Outcome(case, False, f"  {case.expected} is not a regular file")
    expected = case.expected.read_text(encoding="utf-8")
    if case.suite == "render":
        spec = render_spec(case)
        report = compare_traces(Trace.from_csv(expected, str(case.expected)), Trace.from_csv(got), spec.tolerance)
    else:
        report = compare_text(expected, got, case.expected.name)
    return Outcome(case, not report, report)


def _indent(text: str) -> str:
    return "\n".join("    " + line for line in text.rstrip("\n").splitlines())
