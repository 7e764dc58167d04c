"""Lint rules: a registry, discovery from `animotion.compiler.rules`, and `# noqa`.

A rule is a function of the resolved Model. Register one with::

    @rule("W401", "unused-action", "an action no behaviour or scene uses")
    def check(model, ctx):
        yield warning("W401", "...", span)

Every module of the `animotion.compiler.rules` package is imported once, so
dropping a file there adds its rules. Warnings are kept only for the file
being linted (an imported library file is not the user's to fix), and a
`# noqa` / `# noqa: W401, W402` comment on the warning's line silences it.
"""
from __future__ import annotations

import importlib
import pkgutil
import re
from functools import cache, lru_cache
from typing import Callable, Iterable, Mapping

import numpy as np

from animotion.diagnostics import Diagnostic, Span, source_lines, warning
from animotion.records import Frozen, _set

from .model import Model


class LintContext(Frozen):
    __slots__ = ("sources", "main_path", "rig", "plan")
    sources: Mapping[str, str]
    main_path: str
    rig: object | None  # `lint --rig`: the rig file's path, or a loaded Rig (W410 reads its max_speed)
    plan: object | None  # the lowered Plan when the program has no errors (W411 measures it)

    def __init__(self, sources: Mapping[str, str], main_path: str, rig: object | None = None, plan: object | None = None):
        _set(self, "sources", sources)
        _set(self, "main_path", main_path)
        _set(self, "rig", rig)
        _set(self, "plan", plan)


class Rule(Frozen):
    __slots__ = ("code", "name", "summary", "check")
    code: str
    name: str
    summary: str
    check: Callable[[Model, LintContext], Iterable[Diagnostic]]

    def __init__(self, code: str, name: str, summary: str, check: Callable[[Model, LintContext], Iterable[Diagnostic]]):
        _set(self, "code", code)
        _set(self, "name", name)
        _set(self, "summary", summary)
        _set(self, "check", check)


REGISTRY: dict[str, Rule] = {}


def rule(code: str, name: str, summary: str):
    """Decorator: register `check` as lint rule `code`."""

    def register(check):
        if code in REGISTRY and REGISTRY[code].check is not check:
            raise ValueError(f"lint rule {code} is registered twice")
        REGISTRY[code] = Rule(code, name, summary, check)
        return check

    return register


@cache
def discover() -> dict[str, Rule]:
    from . import rules

    for info in pkgutil.iter_modules(rules.__path__):
        importlib.import_module(f"{rules.__name__}.{info.name}")
    return REGISTRY


_NOQA = re.compile(r"#\s*noqa\b(?::\s*(?P<codes>[A-Z]+[0-9]+(?:\s*,\s*[A-Z]+[0-9]+)*))?", re.I)


def noqa_codes(line: str) -> set[str] | None:
    """Codes a line silences: None for none, an empty set for all (bare `# noqa`)."""
    m = _NOQA.search(line)
    if m is None:
        return None
    codes = m.group("codes")
    return {c.strip().upper() for c in codes.split(",")} if codes else set()


@lru_cache(maxsize=8)
def noqa_lines(text: str) -> dict[int, set[str]]:
    """Line number -> the codes its `# noqa` silences (empty: all), for the lines that have one.

    Built once per source text, so checking n warnings costs one scan, not n."""
    if "noqa" not in text.lower():
        return {}
    out: dict[int, set[str]] = {}
    for n, line in enumerate(source_lines(text), 1):
        codes = noqa_codes(line) if "noqa" in line.lower() else None
        if codes is not None:
            out[n] = codes
    return out


def suppressed(d: Diagnostic, sources: Mapping[str, str]) -> bool:
    if d.is_error:  # errors cannot be silenced
        return False
    text = sources.get(d.span.path)
    if not text:
        return False
    codes = noqa_lines(text).get(d.span.line)
    return codes is not None and (not codes or d.code in codes)


def run_rules(model: Model, ctx: LintContext) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for code, r in sorted(discover().items()):
        try:
            with np.errstate(all="ignore"):  # rules evaluate the program's own arithmetic; overflow is its business
                found = list(r.check(model, ctx))
        except Exception as e:  # a broken rule must not take the lint down
            out.append(warning("W400", f"lint rule {code} ({r.name}) failed: {type(e).__name__}: {e}", Span.point(ctx.main_path)))
            continue
        out.extend(d for d in found if d.span.path == ctx.main_path and not suppressed(d, ctx.sources))
    return out
