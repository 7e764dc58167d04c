"""Error recovery: re-parse a broken file one top-level statement at a time.

A statement starts on a line whose first word is a top-level keyword. After a
syntax error we split the file there and parse each piece alone, so one lint
run reports the first error of every broken statement and still builds the
AST of every good one (which the compiler then checks too).
"""
from __future__ import annotations

import re

from animotion.records import Frozen, _set

STATEMENT_KEYWORDS = ("import", "robot", "input", "noise", "function", "action", "behaviour", "inhibit", "need", "filter", "scene")
RENAMED_STATEMENTS = {"drive": "need"}  # old spelling: new one (a located error says so: E110)

# Patterns only a file with syntax errors needs: compiled at their first use (re caches them), not at every start
_START = r"^[ \t]*(?:" + "|".join(STATEMENT_KEYWORDS + ("behavior", *RENAMED_STATEMENTS)) + r")(?![A-Za-z0-9_.])"


_HEAD = r'[ \t]*(action|behaviour|behavior|function|noise|filter|scene)[ \t]+(?:"([^"\n]*)"|([A-Za-z_][A-Za-z0-9_]*(?:[ \t]+[A-Za-z_][A-Za-z0-9_]*)*))'  # noqa: E501 - one case / one pattern reads best whole
_KEYWORD_WORD = r"[ \t]+(?:tempo|group|rise|fall|filter|seed|gains)\b.*"


_INPUT_HEAD = r"[ \t]*input[ \t]+([A-Za-z_][A-Za-z0-9_.]*)"


def statement_name(text: str) -> tuple[str, str] | None:
    """(keyword, name) of a statement that failed to parse, when its head is readable."""
    m = re.match(_INPUT_HEAD, text)
    if m is not None:  # `input mood`: its uses are not unknown functions (the error says inputs are dotted)
        return "input", m.group(1)
    m = re.match(_HEAD, text)
    if m is None:
        return None
    name = m.group(2) if m.group(2) is not None else re.sub(_KEYWORD_WORD, "", m.group(3))
    keyword = "behaviour" if m.group(1) == "behavior" else m.group(1)
    return keyword, " ".join(name.split())


class Chunk(Frozen):
    __slots__ = ("text", "line_offset")
    text: str
    line_offset: int  # lines before the chunk: add to the chunk's line numbers

    def __init__(self, text: str, line_offset: int):
        _set(self, "text", text)
        _set(self, "line_offset", line_offset)


def split_statements(text: str) -> list[Chunk]:
    starts = [m.start() for m in re.finditer(_START, text, re.M)]
    if not starts or starts[0] != 0:
        starts.insert(0, 0)
    chunks = []
    line = 0
    for i, begin in enumerate(starts):
        end = starts[i + 1] if i + 1 < len(starts) else len(text)
        piece = text[begin:end]
        chunks.append(Chunk(piece, line))
        line += piece.count("\n")
    return chunks
