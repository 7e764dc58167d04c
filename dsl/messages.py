"""Turn Lark's parse errors into friendly, located E1xx diagnostics.

Lark reports *which terminals* the parser would have accepted; people want to
hear "expected ')' to close the tuple opened at 3:5". We ask the interactive
parser for the exact set of acceptable terminals (the LALR table's own
expected set is widened by state merging) and look at its value stack to see
which bracket is still open and what it belongs to.
"""
from __future__ import annotations

import unicodedata

from animotion.diagnostics import Diagnostic, Span, error
from animotion.grammar.lark_standalone import Token, UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from .recovery import RENAMED_STATEMENTS, STATEMENT_KEYWORDS

_DESCRIBE = {
    "NAME": "a name",
    "STRING": "a name",
    "NUMBER": "a number",
    "SIGNED": "a number",
    "DURATION": "a duration (e.g. `0.5 s`)",
    "RATE": "a rate (e.g. `0.5 /s`)",
    "INPUT": "an input (e.g. `gaze.x`)",
    "TIME": "`t`",
    "DOF_KIND": "`absolute` or `relative`",
    "FILTERED": "`filtered` or `unfiltered`",
    "BEHAVIOUR": "`behaviour`",
    "NONE": "`none`",
    "$END": "the end of the file",
}
_OPERATORS = {"PLUS", "MINUS", "STAR", "SLASH"}
_OPENERS = {"LPAR": ")", "LBRACE": "}", "LSQB": "]"}
_CLOSERS = {"RPAR", "RBRACE", "RSQB"}
_CLOSER_NAME = {")": "RPAR", "}": "RBRACE", "]": "RSQB"}


class Vocabulary:
    """What each terminal of the grammar looks like, for messages."""

    def __init__(self, terminals):
        self.literal = {t.name: t.pattern.value for t in terminals if t.pattern.type == "str"}
        kw = {name for name, value in self.literal.items() if value in STATEMENT_KEYWORDS}
        self.statement_terminals = kw | {"BEHAVIOUR"}

    def describe(self, name: str) -> str:
        if name in _DESCRIBE:
            return _DESCRIBE[name]
        if name in self.literal:
            return f"`{self.literal[name]}`"
        return name.lower()

    def alternatives(self, expected: set[str]) -> str:
        expected = set(expected)
        parts: list[str] = []
        if self.statement_terminals <= expected:
            expected -= self.statement_terminals
            parts.append("a statement (" + ", ".join(f"`{k}`" for k in STATEMENT_KEYWORDS) + ")")
        if _OPERATORS <= expected:
            expected -= _OPERATORS
            parts.append("an operator")
        descs = sorted({self.describe(n) for n in expected if n != "$END"})
        parts.extend(descs)
        if "$END" in expected and not parts:
            parts.append("the end of the file")
        if len(parts) > 6:
            parts = parts[:6] + ["…"]
        if len(parts) <= 1:
            return parts[0] if parts else "something else"
        return ", ".join(parts[:-1]) + " or " + parts[-1]


def _found(tok: Token) -> str:
    if tok.type == "$END":
        return "the end of the file"
    text = str(tok.value)
    if len(text) > 30:
        text = text[:30] + "…"
    return f"`{text}`"


def _open_bracket(stack: list) -> tuple[Token | None, str]:
    """The innermost bracket still open on the parser's value stack, and what it opens."""
    opened: list[int] = []
    for i, item in enumerate(stack):
        if isinstance(item, Token):
            if item.type in _OPENERS:
                opened.append(i)
            elif item.type in _CLOSERS and opened:
                opened.pop()
    if not opened:
        return None, ""
    i = opened[-1]
    tok = stack[i]
    head = stack[0].type if stack and isinstance(stack[0], Token) else ""
    if tok.type == "LBRACE":
        what = {"ACTION": "action", "ROBOT": "robot", "SCENE": "scene", "BEHAVIOUR": "behaviour"}.get(head, "")
        return tok, f"the {what} block".replace("the  block", "the block")
    if tok.type == "LSQB":
        return tok, "the behaviour item"
    prev = stack[i - 1] if i else None
    parent_brace = len(opened) >= 2 and stack[opened[-2]].type == "LBRACE"
    if isinstance(prev, Token) and prev.type in ("NAME", "STRING", "TRIGGER", "FOLLOW"):
        return tok, "the call"
    if head == "ACTION" and parent_brace:
        return tok, "the tuple"
    return tok, "the parenthesis"


def syntax_diagnostic(e: UnexpectedInput, text: str, path: str, vocab: Vocabulary, line_offset: int = 0) -> Diagnostic:
    if isinstance(e, UnexpectedCharacters):
        line = e.line + line_offset
        char = text[e.pos_in_stream] if 0 <= e.pos_in_stream < len(text) else ""
        span = Span(path, line, e.column, line, e.column + 1)
        if char == '"':
            return error("E108", 'unterminated quoted name: the closing `"` is missing on this line', span)
        if char.isdigit() and not char.isascii():  # `١٢`, `１`, `²`: Python's float() would take some
            name = unicodedata.name(char, "a non-ASCII digit").lower()
            return error("E109", f"numbers are written with the digits 0-9; `{char}` is {name}", span)
        shown = repr(char) if not char.isprintable() or char.isspace() else f"`{char}`"
        return error("E101", f"unexpected character {shown}", span)

    assert isinstance(e, UnexpectedToken)
    tok = e.token
    try:
        expected = set(e.interactive_parser.accepts())
    except Exception:  # accepts() replays the parser; never let a message crash the lint
        expected = set(e.expected)
    stack = list(e.interactive_parser.parser_state.value_stack) if e.interactive_parser else []
    opener, what = _open_bracket(stack)

    def at(line, col, end_line=None, end_col=None) -> Span:
        if end_line is None or end_col is None or (end_line, end_col) <= (line, col):
            end_line, end_col = line, col + 1
        return Span(path, line + line_offset, col, end_line + line_offset, end_col)

    where = f" opened at {opener.line + line_offset}:{opener.column}" if opener is not None else ""
    if tok.type == "$END":
        line = getattr(tok, "end_line", None) or getattr(tok, "line", None) or 1
        col = getattr(tok, "end_column", None) or getattr(tok, "column", None) or 1
        span = at(line, col)
        if opener is not None and _CLOSER_NAME[_OPENERS[opener.type]] in expected:
            return error("E103", f"unexpected end of file: expected `{_OPENERS[opener.type]}` to close {what}{where}", span)
        return error("E103", f"unexpected end of file: expected {vocab.alternatives(expected)}", span)

    span = at(tok.line, tok.column, tok.end_line, tok.end_column)
    if str(tok.value) in RENAMED_STATEMENTS and vocab.statement_terminals & expected:
        new = RENAMED_STATEMENTS[str(tok.value)]
        return error("E110", f"`{tok.value} NAME …` is spelled `{new} NAME …` now (a {new}: the feedback that selects"
                     f" its urge); `{tok.value}` is the mobility event of scenes", span)
    number = tok.type in ("NUMBER", "SIGNED")
    if number and "DURATION" in expected:
        return error("E104", f"a duration needs a unit, e.g. `{tok.value} s` or `{tok.value} ms`", span)
    if number and "RATE" in expected:
        return error("E105", f"a rate needs a unit, e.g. `{tok.value} /s` or `{tok.value} Hz`", span)
    if "INPUT" in expected and "NAME" not in expected and tok.type in ("NAME", "STRING"):
        word = str(tok.value).strip('"').split()[0] if str(tok.value).strip('"').split() else "mood"
        return error("E102", f"`{tok.value}` is not an input name: inputs are dotted, e.g. `{word}.energy` or `gaze.x`", span)
    if "NAME" in expected and tok.type in vocab.literal and str(tok.value).isalpha():
        return error("E102", f'`{tok.value}` is a keyword; quote it to use it as a name: `"{tok.value}"`', span)
    if what == "the tuple" and tok.type == "RPAR":
        return error("E102", "an action tuple has four fields: `(DOF, LOW, HIGH, FUNCTION)`", span)
    closer = _CLOSER_NAME[_OPENERS[opener.type]] if opener is not None else None
    if closer in expected and tok.type not in expected:
        alt = expected - {closer} - _OPERATORS
        if not alt or tok.type in _CLOSERS or tok.type in vocab.statement_terminals:
            return error("E102", f"expected `{_OPENERS[opener.type]}` to close {what}{where}, found {_found(tok)}", span)
    context = f" in {what}{where}" if opener is not None else ""
    return error("E102", f"expected {vocab.alternatives(expected)}{context}, found {_found(tok)}", span)
