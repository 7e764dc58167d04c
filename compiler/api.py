"""The compiler's entry points: compile a file or a string, or build what a CLI command was given."""
from __future__ import annotations

import os
from pathlib import Path

from animotion.diagnostics import AnimotionError, DiagnosticBag, SourceError

from .checks import check
from .imports import Loaded, load
from .lint import LintContext, run_rules, suppressed
from .lower import lower
from .model import CompileResult
from .resolve import build_model


def _compile(main_path: str, loaded: Loaded, rig: object | None = None) -> CompileResult:
    bag: DiagnosticBag = loaded.diagnostics
    syntax_ok = not any(d.code.startswith("E1") for d in bag.items)
    if not loaded.modules:  # the file itself could not be read
        return CompileResult(None, _sorted(bag), loaded.sources, None)
    model = build_model(main_path, loaded.modules, bag)
    checked = check(model, bag)
    plan = None if bag.has_errors else lower(model, checked)
    if syntax_ok:  # rules on a half-parsed file would only add noise
        bag.items.extend(run_rules(model, LintContext(loaded.sources, main_path, rig, plan)))
    return CompileResult(plan, _sorted(bag), loaded.sources, model)


def _sorted(bag: DiagnosticBag):
    return sorted(bag.items, key=lambda d: d.sort_key())


def compile_source(text: str, path: str = "<string>", *, library_dir: str | Path | None = None, parser=None) -> CompileResult:
    """Compile program text; imports resolve from `path`'s folder (the working directory for `<string>`).
    `parser` replaces `dsl.parse` (same signature), e.g. the editor's caching one."""
    return _compile(path, load(path, text=text, library_dir=library_dir, parser=parser))


def compile_file(path: str | os.PathLike, *, library_dir: str | Path | None = None, rig: object | None = None) -> CompileResult:
    """Compile a file; `rig` (a rig file's path) lets the rig-aware lint rules run."""
    path = os.fspath(path)
    return _compile(path, load(path, library_dir=library_dir), rig)


def resolve_path(path: str) -> str:
    """`path` itself, or the library file of that bare name (`pet.act`)."""
    if not os.path.exists(path) and os.path.basename(path) == path:
        from animotion.library import path_of

        found = path_of(path)
        if found is not None:
            return str(found)
    return path


def build(path: str) -> CompileResult:
    """What every CLI command runs: an .act file, a library name or a compiled .plan → a Plan.

    Raises SourceError (carrying the sources, for carets) when the program has
    errors, PlanError for an unreadable plan file.
    """
    path = resolve_path(os.fspath(path))
    if path.endswith(".plan"):
        from animotion.runtime.plan import Plan

        if not os.path.isfile(path):
            raise AnimotionError(f"cannot read plan `{path}`: no such file")
        return CompileResult(Plan.load(path), [], {}, None)
    result = compile_file(path)
    if result.has_errors:
        raise SourceError([d for d in result.diagnostics if d.is_error or not suppressed(d, result.sources)], result.sources)
    return result
