"""The language's keywords, read from the Lark grammar itself (so the editor grammar,
completion and hover cannot drift from what the parser accepts)."""
from __future__ import annotations

import re
from functools import cache

_WORD = re.compile(r"^[a-z]+$")
_ALTERNATION = re.compile(r"^\(\?:([a-z|]+)\)$")  # DOF_KIND: "absolute" | "relative" compiles to (?:absolute|relative)
_RESERVED = re.compile(r"^\(\?!\(\?:([a-z|]+)\)")  # NAME starts with (?!(?:import|robot|...)


@cache
def keywords() -> tuple[str, ...]:
    """Every word the grammar spells out as a literal (`action`, `rest`, `absolute`, `t`…), sorted."""
    from .parser import grammar

    words: set[str] = set()
    for t in grammar().terminals:
        value = t.pattern.value
        if t.pattern.type == "str" and _WORD.match(value):
            words.add(value)
        elif t.pattern.type == "re" and (m := _ALTERNATION.match(value)):
            words.update(m.group(1).split("|"))
    return tuple(sorted(words))


@cache
def reserved() -> tuple[str, ...]:
    """The words a NAME may not be (the grammar's NAME terminal lists them), sorted."""
    from .parser import grammar

    (name,) = [t for t in grammar().terminals if t.name == "NAME"]
    m = _RESERVED.match(name.pattern.value)
    assert m, "the NAME terminal no longer starts with its reserved-word lookahead"
    return tuple(sorted(m.group(1).split("|")))


from .recovery import STATEMENT_KEYWORDS as STATEMENTS  # noqa: E402 — the statement words, kept there for recovery

__all__ = ["EVENTS", "STATEMENTS", "keywords", "reserved"]

EVENTS = ("select", "release", "look", "drive", "stop", "set", "tempo", "rest", "filter")
