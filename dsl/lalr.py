"""The parse, lean: Lark's LALR tables run by our own loop, straight to the AST, without Lark.

`grammar/act_lean.py` holds the parser of `grammar/act_tables.py` as plain
tables, read at build time from Lark's own runtime objects
(`grammar.tables.render_lean`). This loop runs them; on text without a syntax
error it gives the AST that Lark's parser with our `Built` trees gives (a
test parses every file and generated programs both ways), at a fraction of
the cost, and a start that parses never imports Lark's runtime:

* **One scanner, dispatched on the first character.** Lark's contextual
  lexer compiles a union of the terminals each state accepts (75 sets, ~900
  `re.compile` calls in a fresh process) and tries every alternative in turn.
  Here the terminals keep Lark's order (priority, width, length, name), and
  for each first character only those that can start with it are tried, in
  runs compiled once and shared between characters (names and keywords are
  one run for every letter). A union takes its first alternative that
  matches and every state's set keeps that order, so a match the state
  accepts is the one its own scanner would give; otherwise the state's later
  terminals are tried one by one, the first to match being again its answer.
  This is exact because no terminal of the grammar is retyped by Lark (a
  string also matched by a regex): the build checks that.
* **Reductions as data.** Each rule's entry says what Lark's tree builder
  does (children kept or spliced, placeholders for absent optionals, a single
  child standing for a `?rule`); the loop does it and propagates positions as
  Lark's `propagate_positions` does, onto `transform.Node`s that the rule
  methods of `transform.ToAst` turn into AST as their parent is made.

A syntax error raises `Unparsed`: the caller parses again with Lark, whose
exception carries the parser state the syntax messages are made from.
"""
from __future__ import annotations

import re
from functools import cache

from .transform import Node, ToAst, Token, convert

OTHER = "\x80"  # the first-character key of every character past ASCII


class Unparsed(Exception):
    """The lean parse stopped at a syntax error; Lark's parser reports it."""


@cache
def lean() -> LeanParser | None:
    """The parser of the committed lean tables, once per process; None if they are stale."""
    from animotion.grammar import act_lean, tables

    if act_lean.GRAMMAR != tables.grammar_text():
        return None
    return LeanParser(act_lean)


class LeanParser:
    """Parses text to the AST Lark's parser gives, for text without syntax errors."""

    def __init__(self, tables) -> None:
        self._order = [name for name, _regexp, _first in tables.TERMINALS]
        self._rank = {name: i for i, name in enumerate(self._order)}
        self._patterns = {name: regexp for name, regexp, _first in tables.TERMINALS}
        self._firsts = {name: frozenset(first) for name, _regexp, first in tables.TERMINALS}
        self._ignore = frozenset(tables.IGNORE)
        self._newline = frozenset(tables.NEWLINE)
        sets = [frozenset(s) for s in tables.SETS]
        self._accepts = [sets[i] for i in tables.ACCEPTS]
        self._states = tables.STATES
        # a rule: (goto symbol, children, how to build) with "how" None for a `?rule` of one child
        # (the child stands for it as it is: Lark copies only its own span into its container's)
        self._rules = [(origin, size, None if spec is None else _build(size, *spec)) for origin, size, spec in tables.RULES]
        self._start, self._end = tables.START, tables.END
        self._runs: dict[str, tuple[re.Pattern, ...]] = {}
        self._unions: dict[tuple[str, ...], re.Pattern] = {}
        self._later: dict[tuple[frozenset[str], str], list[str]] = {}

    # ------------------------------------------------------------ lexer
    def _runs_for(self, ch: str) -> tuple[re.Pattern, ...]:
        """The unions to try in turn at a character `ch`: the terminals that can start with it, in
        the order, cut into runs of terminals that can start with the same characters."""
        key = ch if ch < OTHER else OTHER
        runs = self._runs.get(key)
        if runs is None:
            groups: list[list[str]] = []
            for name in self._order:
                if key not in self._firsts[name]:
                    continue
                if groups and self._firsts[groups[-1][-1]] == self._firsts[name]:
                    groups[-1].append(name)
                else:
                    groups.append([name])
            runs = self._runs[key] = tuple(self._union(tuple(g)) for g in groups)
        return runs

    def _union(self, names: tuple[str, ...]) -> re.Pattern:
        union = self._unions.get(names)
        if union is None:
            union = self._unions[names] = re.compile("|".join(f"(?P<{n}>{self._patterns[n]})" for n in names))
        return union

    def _in_state(self, names: frozenset[str], first: str, text: str, pos: int) -> tuple[str, str] | None:
        """The state's own scanner's answer where the union matched `first`, a terminal the state
        does not accept: of its terminals after `first` in the order, the first that matches (those
        before it did not match here, or the union would have taken one)."""
        key = (names, first)
        later = self._later.get(key)
        if later is None:
            rank = self._rank[first]
            later = self._later[key] = [n for n in self._order[rank + 1:] if n in names]
        ch = text[pos]
        ch = ch if ch < OTHER else OTHER
        for name in later:
            if ch in self._firsts[name]:  # compiled only when it can match here
                m = self._union((name,)).match(text, pos)
                if m:
                    return name, m.group()
        return None

    # ------------------------------------------------------------ parser
    def parse(self, text: str, conv: ToAst) -> Node:
        """The root node of `text` (its children AST already); `Unparsed` at a syntax error."""
        runs_at, runs_for = self._runs.get, self._runs_for
        accepts, table, rules = self._accepts, self._states, self._rules
        ignore, newline = self._ignore, self._newline
        new_token = object.__new__
        states = [self._start]
        values: list = []
        pos, line, line_start, end = 0, 1, 0, len(text)
        last = self._end
        while True:
            if pos < end:
                ch = text[pos]
                for union in runs_at(ch) or runs_for(ch):
                    m = union.match(text, pos)
                    if m is not None:
                        break
                else:
                    raise Unparsed
                kind, value = m.lastgroup, m.group()
                names = accepts[states[-1]]
                if kind not in names:
                    got = self._in_state(names, kind, text, pos)
                    if got is None:
                        raise Unparsed
                    kind, value = got
                start, start_line, column = pos, line, pos - line_start + 1
                pos += len(value)
                if kind in newline:
                    n = value.count("\n")
                    if n:
                        line += n
                        line_start = start + value.rindex("\n") + 1
                if kind in ignore:
                    continue
                tok = new_token(Token)
                tok.type, tok.value, tok.line, tok.column = kind, value, start_line, column
                tok.end_line, tok.end_column = line, pos - line_start + 1
            else:  # the end: reduce to the start symbol (Lark's tables never shift $END)
                kind, tok = "$END", None
            state = states[-1]
            while True:  # reduce until the token shifts
                try:
                    act = table[state][kind]
                except KeyError:
                    raise Unparsed from None
                if act >= 0:
                    if tok is None:
                        raise Unparsed
                    states.append(act)
                    values.append(tok)
                    break
                origin, size, build = rules[~act]
                if build is None:  # a `?rule` of one child: the child, in the rule's place
                    state = states[-1] = table[states[-2]][origin]
                else:
                    if size:
                        children = values[-size:]
                        del states[-size:]
                        del values[-size:]
                    else:
                        children = []
                    values.append(build(conv, children))
                    state = table[states[-1]][origin]
                    states.append(state)
                if tok is None and state == last:
                    return values[-1]


def _position(children: list, first: bool) -> tuple[int, int] | None:
    """(line, column) where the first child with a position starts, or where the last ends: as
    Lark's `propagate_positions` takes them (a node's container span, which includes the
    brackets a `?rule` dropped around it)."""
    for c in (children if first else reversed(children)):
        kind = type(c)
        if kind is Token:
            return (c.line, c.column) if first else (c.end_line, c.end_column)
        if kind is Node and not c.empty:
            if first:
                return (c.line if c.container_line is None else c.container_line,
                        c.column if c.container_line is None else c.container_column)
            return (c.end_line if c.container_end_line is None else c.container_end_line,
                    c.end_column if c.container_end_line is None else c.container_end_column)
    return None


def _build(size: int, name: str, include: list, tail: int, expand1: bool):
    """The reduction of one rule: Lark's child filter, placeholders, single-child expansion and
    tree class (our `Node`, its children converted by `transform.convert`), with positions."""
    # every child kept, in order, nothing spliced or put before: the children are the node's
    plain = len(include) == size and all(i == n and not splice and not nones
                                         for n, (i, splice, nones) in enumerate(include))
    spliced = name[0] == "_"  # an inlined rule: its parent takes its children as they are

    def build(conv: ToAst, children: list):
        if plain:
            kept = children if not tail else children + [None] * tail
        else:
            kept = []
            for i, splice, nones in include:
                if nones:
                    kept += [None] * nones
                if splice:  # a left-recursive list's node: take its list as it is (Lark does)
                    if kept:
                        kept += children[i].children
                    else:
                        kept = children[i].children
                else:
                    kept.append(children[i])
            if tail:
                kept += [None] * tail
        if expand1 and len(kept) == 1:
            node = kept[0]
            if type(node) is Node:  # standing for the rule: its container span is the rule's
                first, last = _position(children, True), _position(children, False)
                if first is not None:
                    if node.line is None:
                        node.line, node.column, node.empty = first[0], first[1], False
                    node.container_line, node.container_column = first
                if last is not None:
                    if node.end_line is None:
                        node.end_line, node.end_column, node.empty = last[0], last[1], False
                    node.container_end_line, node.container_end_column = last
            return node
        node = Node(name, kept, 0) if spliced else Node(name, *convert(conv, kept))
        first = _position(children, True)
        if first is not None:
            node.line, node.column = first
            node.empty = False
        last = _position(children, False)
        if last is not None:
            node.end_line, node.end_column = last
            node.empty = False
        return node

    return build
