"""Parse .act text into an AST and syntax diagnostics; never raises on bad input."""
from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING

from animotion.diagnostics import Diagnostic, Span, error
from animotion.grammar import tables

from . import ast
from .lalr import Unparsed, lean
from .recovery import split_statements, statement_name
from .source import MAX_LINE, blank_long_lines, normalize_newlines
from .transform import TooDeep, building, built_class

if TYPE_CHECKING:
    from animotion.grammar.lark_standalone import Lark


@cache
def grammar() -> Lark:
    """Lark's LALR parser, once per process: the committed tables, loaded by the committed
    standalone runtime (no `lark` import) when they match the packaged grammar and were
    written by the same Lark; else built from the grammar by the lark package (slow).
    Its trees are `transform.Built`: the AST is made during the parse. A parse runs the
    lean parser (`dsl/lalr.py`) and comes here only for a syntax error's context."""
    from animotion.grammar import act_tables, lark_standalone
    from animotion.grammar.lark_standalone import Lark

    text = tables.grammar_text()
    if act_tables.GRAMMAR == text and act_tables.LARK_VERSION == lark_standalone.__version__:
        # the loader Lark's standalone parsers call (Lark_StandAlone), with our tree class
        return Lark._load_from_dict(act_tables.DATA, act_tables.MEMO, tree_class=built_class())
    # a fresh strict build, serialized and loaded the same way: the same classes of tokens,
    # trees and errors whichever path made the parser
    data, memo = tables.serialized(text)
    return Lark._load_from_dict(data, memo, tree_class=built_class())


@cache
def _vocabulary():
    from .messages import Vocabulary

    return Vocabulary(grammar().terminals)


def _syntax_error() -> type[Exception]:
    """Lark's syntax error class: an `except` clause evaluates it only when something is raised,
    so a parse without errors never imports Lark's runtime."""
    from animotion.grammar.lark_standalone import UnexpectedInput

    return UnexpectedInput


def _parse_piece(text: str, path: str, line_offset: int) -> tuple[tuple[ast.Decl, ...], Diagnostic | None]:
    try:
        with building(path, line_offset) as conv:
            parser = lean()
            try:
                if parser is None:  # stale lean tables (a grammar being edited): Lark's parser
                    raise Unparsed
                tree = parser.parse(text, conv)
            except Unparsed:  # a syntax error: Lark's parser finds it again, with its context
                tree = grammar().parse(text)
    except _syntax_error() as e:
        from .messages import syntax_diagnostic

        return (), syntax_diagnostic(e, text, path, _vocabulary(), line_offset)
    except TooDeep:
        line, col = _first_token(text)
        first = line + line_offset
        span = Span(path, first, col, first, 2)
        return (), error("E106", "expression nested too deeply (more than a few hundred levels)", span)
    return conv.root(tree), None


def _first_token(text: str) -> tuple[int, int]:
    """(line, column) of the first token: where the statement that nests too deeply starts."""
    try:
        tok = next(iter(grammar().lex(text)))
        return tok.line, tok.column
    except Exception:  # noqa: BLE001 - only a position for a message; the parse already failed
        return 1, 1


def parse(text: str, path: str = "<string>") -> tuple[ast.Module, list[Diagnostic]]:
    """Parse `text`; on syntax errors, recover statement by statement and report each."""
    text = normalize_newlines(text)
    text, diags = blank_long_lines(text, path)
    body, first_error = _parse_piece(text, path, 0)
    broken: list[tuple[str, str]] = []
    if first_error is not None:
        decls: list[ast.Decl] = []
        for chunk in split_statements(text):
            if not chunk.text.strip():
                continue
            got, err = _parse_piece(chunk.text, path, chunk.line_offset)
            decls.extend(got)
            if err is not None:
                diags.append(err)
                head = statement_name(chunk.text)
                if head is not None:
                    broken.append(head)
        if not any(d.code != "E107" for d in diags):  # the split hid the error: keep the first one
            diags.append(first_error)
        body = tuple(decls)
    n_lines = text.count("\n") + 1
    module = ast.Module(path, tuple(body), Span(path, 1, 1, n_lines, len(text) - text.rfind("\n")), tuple(broken))
    return module, diags


class StatementCache:
    """`parse` for an editor that re-checks on every keystroke: each top-level statement is
    parsed once per (text, position) and reused, so typing inside one statement re-parses only
    it. Used only when every statement parses on its own; otherwise (a syntax error, or a
    statement split oddly across lines) it is exactly `parse`. Same signature as `parse`."""

    def __init__(self, limit: int = 20_000):
        self._done: dict[tuple[str, str, int], tuple[ast.Decl, ...]] = {}
        self.limit = limit

    def __call__(self, text: str, path: str = "<string>") -> tuple[ast.Module, list[Diagnostic]]:
        text = normalize_newlines(text)
        if len(text) > MAX_LINE and any(len(line) > MAX_LINE for line in text.split("\n")):
            return parse(text, path)
        body: list[ast.Decl] = []
        fresh: dict[tuple[str, str, int], tuple[ast.Decl, ...]] = {}
        for chunk in split_statements(text):
            key = (path, chunk.text, chunk.line_offset)
            got = self._done.get(key)
            if got is None:
                got, err = _parse_piece(chunk.text, path, chunk.line_offset)
                if err is not None:
                    return parse(text, path)
            fresh[key] = got
            body.extend(got)
        if len(self._done) > self.limit:
            self._done.clear()
        self._done.update(fresh)
        n_lines = text.count("\n") + 1
        return ast.Module(path, tuple(body), Span(path, 1, 1, n_lines, len(text) - text.rfind("\n"))), []
