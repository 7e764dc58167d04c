"""Reporting n diagnostics on one file splits it into lines once, not n times (issue 9).

The time itself is measured in benchmarks/compile.py; here a str that counts
its own splits guards against a return of the per-diagnostic rescan.
"""
from __future__ import annotations

from animotion.compiler import compile_source
from animotion.compiler.lint import suppressed
from animotion.diagnostics import Span, format_text, warning

from conftest import ROBOT


class CountingText(str):
    """Source text that counts how often it is split or scanned line by line."""

    splits = 0

    def split(self, *a, **k):
        CountingText.splits += 1
        return super().split(*a, **k)

    def splitlines(self, *a, **k):
        CountingText.splits += 1
        return super().splitlines(*a, **k)


def many_warnings(n: int, path: str = "big.act") -> tuple[list, str]:
    lines = [f"function F{i} = rsin(t)  # noqa: W499" if i % 2 else f"function F{i} = rsin(t)" for i in range(n)]
    diags = [warning("W402", f"function F{i} is not used", Span(path, i + 1, 10, i + 1, 12)) for i in range(n)]
    return diags, "\n".join(lines) + "\n"


def test_formatting_n_diagnostics_splits_the_source_once():
    diags, text = many_warnings(2000)
    CountingText.splits = 0
    out = format_text(diags, {"big.act": CountingText(text)})
    assert CountingText.splits <= 1
    assert out.count("warning[W402]") == 2000
    assert "1234 | function F1233 = rsin(t)" in out  # each caret block shows its own line


def test_checking_noqa_for_n_warnings_scans_the_source_once():
    diags, text = many_warnings(2000)
    CountingText.splits = 0
    sources = {"big.act": CountingText(text)}
    assert not any(suppressed(d, sources) for d in diags)  # the noqa names another code
    assert CountingText.splits <= 1
    silenced = [warning("W499", "x", d.span) for d in diags]
    assert [suppressed(d, sources) for d in silenced] == [i % 2 == 1 for i in range(2000)]


def test_a_form_feed_does_not_shift_the_caret_line():
    # Lark (and so every span) counts lines at "\n" only; splitlines() would also break at \f
    text = "robot r {\n\f    dof A absolute\n}\naction X { (B, 0, 1, rsin) }\n"
    d = warning("W499", "here", Span("f.act", 4, 13, 4, 14))
    assert "   4 | action X { (B, 0, 1, rsin) }" in format_text([d], {"f.act": text})


def test_a_crlf_source_shows_its_line_without_the_carriage_return():
    d = warning("W499", "here", Span("r.toml", 2, 1, 2, 2))
    out = format_text([d], {"r.toml": "a = 1\r\nb = 2\r\n"})
    assert "   2 | b = 2\n" in out


def test_upper_case_noqa_silences_too():
    # the function noqa_codes() has always read the upper-case form; the whole-file pre-check used to look for lower case only
    result = compile_source(ROBOT + "action A { }  # NOQA: W401\n", "p.act")
    assert [d for d in result.diagnostics if d.code == "W401"] == []
