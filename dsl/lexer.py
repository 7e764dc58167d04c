"""Root-first lexing: the contextual lexer's tokens without a regex compiled per parser state.

Lark's contextual lexer gives each parser state its own scanner: one regex of
the terminals that state accepts, compiled the first time the state is reached
(~40 of them in a file like pet.act, most of the parse's start-up). Here each
state first tries the root scanner (one regex of every terminal) and keeps its
match when that terminal is one the state accepts; only otherwise does the
state's own scanner run (built lazily, as before).

The tokens are the same. A scanner is the alternation of its terminals in one
order (priority, longest possible match, longest literal, name), and a state's
list is the root's filtered; Python's alternation takes the first alternative
that matches, and Lark's splitting into several regexes (Python's old group
limit) keeps the order. So when the root's first match is terminal T and the
state accepts T, every terminal before T in the state's list is one the root
tried first and did not match: the state's scanner would have matched T too,
with the same text. That needs the lists to be filters of one another, which
Lark's keyword embedding breaks (a literal matched by a regex terminal leaves
the list and comes back through a callback): `install` applies only when the
root has no such callback, and then no state has one either (a state's
literals and regexes are a subset of the root's). Flags, bytes mode and the
ignored terminals are the one configuration all the lexers share. A miss, and
an error, is the state's own scanner's: the same error, position and expected
set."""
from __future__ import annotations

from typing import Callable, Optional

from animotion.grammar.lark_standalone import ContextualLexer, Lark

_Match = Callable[[object, int], Optional[tuple[str, str]]]


def install(parser: Lark) -> bool:
    """Make `parser`'s contextual lexer root-first; False (nothing changed) where the tokens
    could differ: another lexer, user callbacks, or keywords embedded in a regex terminal."""
    contextual = getattr(parser.parser, "lexer", None)
    if type(contextual) is not ContextualLexer:
        return False
    root = contextual.root_lexer
    if root.user_callbacks:
        return False
    scanner = root.scanner  # builds root.callback: one entry per regex terminal with embedded literals
    if root.callback:
        return False
    for lexer in {id(lx): lx for lx in contextual.lexers.values()}.values():
        # what the state's own _build_scanner would set: no callbacks (see above); set here
        # because next_token reads it and the state's scanner may never be built
        lexer.callback = {}
        lexer.match = _root_first(scanner.match, frozenset(t.name for t in lexer.terminals), lexer.match)
    return True


def _root_first(root: _Match, accepts: frozenset[str], own: _Match) -> _Match:
    def match(text, pos):
        res = root(text, pos)
        if res is not None and res[1] in accepts:
            return res
        return own(text, pos)

    return match
