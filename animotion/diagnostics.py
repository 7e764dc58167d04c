"""Source spans, diagnostics and the one error hierarchy of animotion.

Every layer reports through these types, so this module imports nothing but the
standard library: the runtime (which never sees lark) uses it for rig-file and
plan-file errors, the front end for syntax and semantic errors.

Columns and lines are 1-based, as in gcc and ruff. ``end_col`` is exclusive.
"""
from __future__ import annotations

import os
from functools import lru_cache
from typing import Iterable, Mapping, Sequence

from animotion.records import Frozen, Record, _set


class Span(Frozen):
    """Where something stands in a source file."""

    __slots__ = ("path", "line", "col", "end_line", "end_col")
    path: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __init__(self, path: str, line: int, col: int, end_line: int, end_col: int) -> None:
        _set(self, "path", path)
        _set(self, "line", line)
        _set(self, "col", col)
        _set(self, "end_line", end_line)
        _set(self, "end_col", end_col)

    @staticmethod
    def point(path: str, line: int = 1, col: int = 1) -> "Span":
        return Span(path, line, col, line, col + 1)

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}"


class Related(Frozen):
    """A second place a diagnostic points at ("first defined here")."""

    __slots__ = ("span", "message")
    span: Span
    message: str

    def __init__(self, span: Span, message: str) -> None:
        _set(self, "span", span)
        _set(self, "message", message)


class Diagnostic(Frozen):
    __slots__ = ("severity", "code", "message", "span", "related")
    severity: str  # "error" | "warning"
    code: str  # E1xx syntax, E2xx names/imports, E3xx checks, W4xx lint, E5xx rig
    message: str
    span: Span
    related: tuple[Related, ...]

    def __init__(self, severity: str, code: str, message: str, span: Span, related: tuple[Related, ...] = ()) -> None:
        _set(self, "severity", severity)
        _set(self, "code", code)
        _set(self, "message", message)
        _set(self, "span", span)
        _set(self, "related", related)

    @property
    def is_error(self) -> bool:
        return self.severity == "error"

    def sort_key(self) -> tuple:
        return (self.span.path, self.span.line, self.span.col, self.code, self.message)

    def as_json(self) -> dict:
        s = self.span
        return {
            "path": s.path,
            "line": s.line,
            "col": s.col,
            "end_line": s.end_line,
            "end_col": s.end_col,
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
        }


def error(code: str, message: str, span: Span, *related: Related) -> Diagnostic:
    return Diagnostic("error", code, message, span, tuple(related))


def warning(code: str, message: str, span: Span, *related: Related) -> Diagnostic:
    return Diagnostic("warning", code, message, span, tuple(related))


def display_path(path: str) -> str:
    """Relative to the working directory when the file lies below it (as ruff prints)."""
    if path.startswith("<"):
        return path
    try:
        rel = os.path.relpath(path)
    except ValueError:  # another drive on Windows
        return path
    return path if rel.startswith("..") else rel


@lru_cache(maxsize=8)
def source_lines(text: str) -> tuple[str, ...]:
    """`text` split into lines as spans count them: at "\n" only (a form feed or
    U+2028 is not a line break to Lark or tomllib), without a trailing "\r".

    Cached, so reporting n diagnostics on one file splits it once, not n times."""
    return tuple(line[:-1] if line.endswith("\r") else line for line in text.split("\n"))


def source_line(text: str | None, line: int) -> str | None:
    """Line `line` (1-based) of `text`, or None when there is no such line."""
    if text is None:
        return None
    lines = source_lines(text)
    return lines[line - 1] if 1 <= line <= len(lines) else None


def _caret_block(text: str | None, span: Span) -> list[str]:
    src = source_line(text, span.line)
    if src is None:
        return []
    if len(src) > 200:  # a 10 MB line is not worth echoing
        start = max(0, span.col - 60)
        src = ("…" if start else "") + src[start : start + 120] + "…"
        col = span.col - start + (1 if start else 0)
    else:
        col = span.col
    src = src.replace("\t", " ")
    width = span.end_col - span.col if span.end_line == span.line else len(src) - col + 1
    width = max(1, min(width, max(1, len(src) - col + 1)))
    gutter = f"{span.line:>4} | "
    return [gutter + src, " " * (len(gutter) + col - 1) + "^" * width]


def format_text(diags: Iterable[Diagnostic], sources: Mapping[str, str] | None = None) -> str:
    """gcc/ruff concise form, each followed by the source line and a caret."""
    sources = sources or {}
    out: list[str] = []
    for d in sorted(diags, key=Diagnostic.sort_key):
        out.append(f"{display_path(d.span.path)}:{d.span.line}:{d.span.col}: {d.severity}[{d.code}]: {d.message}")
        out.extend(_caret_block(sources.get(d.span.path), d.span))
        for r in d.related:
            out.append(f"{display_path(r.span.path)}:{r.span.line}:{r.span.col}: note: {r.message}")
    return "\n".join(out) + ("\n" if out else "")


def format_json(diags: Iterable[Diagnostic]) -> str:
    import json  # here: every start (`animotion --help` too) imports this module, few print JSON

    items = []
    for d in sorted(diags, key=Diagnostic.sort_key):
        item = d.as_json()
        item["path"] = display_path(item["path"])
        items.append(item)
    return json.dumps(items, indent=2) + "\n"


# ---------------------------------------------------------------- errors


class AnimotionError(Exception):
    """Base of every error animotion raises on purpose."""


class SourceError(AnimotionError):
    """A program (or rig file) has errors; carries every diagnostic found."""

    def __init__(self, diagnostics: Sequence[Diagnostic], sources: Mapping[str, str] | None = None):
        self.diagnostics = list(diagnostics)
        self.sources = dict(sources or {})
        first = self.diagnostics[0] if self.diagnostics else None
        super().__init__(f"{first.span}: {first.message}" if first else "source error")

    def render(self) -> str:
        return format_text(self.diagnostics, self.sources)


class PlanError(AnimotionError):
    """A plan file cannot be read (wrong format version, corrupt, not a plan)."""


class OutputError(AnimotionError):
    """An output file that may not or cannot be written: not a regular file, a
    symbolic link, a source, or in a missing or read-only folder (exit 2)."""


class CommandError(AnimotionError):
    """A runtime command names something the plan does not have."""


class DriverError(AnimotionError):
    """Motor driver failure (after pypot: Dxl error → communication)."""


class DriverCommunicationError(DriverError):
    """The device answered with something we could not understand, or the port failed."""


class DiagnosticBag(Record):
    """Collects diagnostics while a pass runs, so one run reports every problem."""

    _fields = ("items",)
    items: list[Diagnostic]

    def __init__(self, items: list[Diagnostic] | None = None):
        # a field not given starts empty, a fresh one each (the dataclass's default factories)
        self.items = [] if items is None else items

    def add(self, d: Diagnostic) -> None:
        self.items.append(d)

    def error(self, code: str, message: str, span: Span, *related: Related) -> None:
        self.items.append(error(code, message, span, *related))

    def warning(self, code: str, message: str, span: Span, *related: Related) -> None:
        self.items.append(warning(code, message, span, *related))

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self.items)


def suggest(name: str, candidates: Iterable[str]) -> str | None:
    """The "did you mean" of every message about a missing name (compiler and runtime alike):
    the closest candidate -- an exact match ignoring case first, then difflib's best."""
    import difflib

    pool = list(dict.fromkeys(candidates))
    lowered = {c.lower(): c for c in pool}
    if name.lower() in lowered:
        return lowered[name.lower()]
    close = difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.6)
    return lowered[close[0]] if close else None
