"""Parse tree → AST, during the parse. Purely structural: no lookups, no range checks.

The AST is made in the LALR parse itself, bottom-up, with no second walk over a
finished tree: as each node is made, its children (nodes whose positions are
complete by then, and tokens) are turned into AST by the rule methods of
`ToAst` (`convert`). Both parsers do it this way: the lean one (`dsl/lalr.py`)
with its `Node`s, and Lark's, loaded with `built_class()` as its tree class for
a syntax error's context. Children are filtered and positions propagated as
Lark does for its own trees. (Lark's `transformer=` option would do the same
but cannot pass rules their positions.)

Leaves (names, numbers, durations, rates, inputs, `t`) reach us as tokens and
become AST leaves in `__default_token__`; rules get the propagated positions
through `meta`.
"""
from __future__ import annotations

import re
import threading
from functools import cache

from animotion.diagnostics import Span

from . import ast

_BLANKS = re.compile(r"\s+")
_QUANTITY = re.compile(r"(-?[0-9.eE+-]+?)[ \t]*(ms|s|/[ \t]*s|Hz)$")
_SCALE = {"s": 1.0, "ms": 1e-3, "/s": 1.0, "Hz": 1.0}


def parse_quantity(text: str) -> tuple[float, str]:
    m = _QUANTITY.match(text)
    assert m, text  # the lexer only makes DURATION/RATE tokens of this shape
    unit = m.group(2).replace(" ", "").replace("\t", "")
    return float(m.group(1)) * _SCALE[unit], unit


def _expr(x):
    """A bare name in an expression means that function of t."""
    return ast.NameRef(x, x.span) if isinstance(x, ast.Name) else x


# A tree deeper than this (the file's and the statement's levels included) is refused (E106):
# later passes recurse over the tree (the old tree walk gave out at ~490 levels).
MAX_DEPTH = 400


class TooDeep(Exception):
    """An expression nested more than MAX_DEPTH levels."""


class Token:
    """A terminal as the rule methods see it (Lark's tokens are copied to these): its kind, its
    text and where it starts and ends (1-based lines and columns; the end column is past it)."""

    __slots__ = ("type", "value", "line", "column", "end_line", "end_column")

    @classmethod
    def of(cls, tok) -> Token:
        new = object.__new__(cls)
        new.type, new.value, new.line, new.column = tok.type, tok.value, tok.line, tok.column
        new.end_line, new.end_column = tok.end_line, tok.end_column
        return new

    def __eq__(self, other) -> bool:
        return type(other) is Token and (self.type, self.value) == (other.type, other.value)

    def __hash__(self) -> int:
        return hash((self.type, self.value))

    def __repr__(self) -> str:
        return f"Token({self.type!r}, {self.value!r})"


class Node:
    """A rule's node in the lean parse (`dsl/lalr.py`), its children converted as it is made.
    Its positions are Lark's `meta` (it is its own `meta`): unset (None) while `empty`; the
    `container_*` span, where set, also covers the brackets of a `?rule` it stands for."""

    __slots__ = ("data", "children", "depth", "empty", "line", "column", "end_line", "end_column",
                 "container_line", "container_column", "container_end_line", "container_end_column")

    def __init__(self, data: str, children: list, depth: int) -> None:
        self.data, self.children, self.depth, self.empty = data, children, depth, True
        self.line = self.column = self.end_line = self.end_column = None
        self.container_line = self.container_column = self.container_end_line = self.container_end_column = None

    @property
    def meta(self) -> Node:
        return self


class ToAst:
    """The rule methods `(meta, children) -> AST`, for one source `path`."""

    def __init__(self, path: str, line_offset: int = 0):
        self.path = path
        self.off = line_offset  # when a recovered statement is parsed on its own

    def root(self, tree):
        """The AST of the parser's root node (its children are AST already)."""
        return _node(self, tree)

    def _span(self, meta) -> Span:
        if getattr(meta, "empty", True):
            return Span.point(self.path, self.off + 1)
        return Span(self.path, meta.line + self.off, meta.column, meta.end_line + self.off, meta.end_column)

    def _tok(self, tok) -> Span:
        return Span(self.path, tok.line + self.off, tok.column, tok.end_line + self.off, tok.end_column)

    # ------------------------------------------------------------ leaves
    def __default_token__(self, tok):
        kind = tok.type
        if kind == "NAME":
            return ast.Name(_BLANKS.sub(" ", tok.value), self._tok(tok))
        if kind == "STRING":
            return ast.Name(_BLANKS.sub(" ", tok.value[1:-1]).strip(), self._tok(tok), quoted=True)
        if kind in ("NUMBER", "SIGNED"):
            return ast.Number(float(tok.value), self._tok(tok))
        if kind in ("DURATION", "RATE"):
            value, unit = parse_quantity(tok.value)
            return ast.Quantity(value, unit, self._tok(tok))
        if kind == "INPUT":
            return ast.InputRef(tok.value, self._tok(tok))
        if kind == "TIME":
            return ast.Time(self._tok(tok))
        # keywords kept as tokens (DOF_KIND, FILTERED, BEHAVIOUR, NONE, LOOP): ours, from either parser
        return tok if type(tok) is Token else Token.of(tok)

    # ------------------------------------------------------------ expressions
    def neg(self, meta, children):
        return ast.Unary("neg", _expr(children[0]), self._span(meta))

    def _binary(op):  # noqa: N805 - a method factory used while the class is built
        def method(self, meta, children):
            return ast.Binary(op, _expr(children[0]), _expr(children[1]), self._span(meta))

        return method

    add, sub, mul, div = _binary("add"), _binary("sub"), _binary("mul"), _binary("div")

    def call(self, meta, children):
        return ast.Call(children[0], tuple(_expr(c) for c in children[1:]), self._span(meta))

    def follow(self, meta, children):
        return ast.Follow(children[0], children[1], self._span(meta))

    def trigger(self, meta, children):
        return ast.Trigger(_expr(children[0]), tuple(children[1:]), self._span(meta))

    def keys(self, meta, children):
        keys = tuple(c for c in children if isinstance(c, ast.Key))
        loop = any(type(c) is Token and c.type == "LOOP" for c in children)
        return ast.Keys(keys, loop, self._span(meta))

    def key(self, meta, children):
        return ast.Key(children[0], children[1], len(children) > 2, self._span(meta))

    def _option(key):  # noqa: N805
        def method(self, meta, children):
            return ast.TriggerOption(key, children[0], self._span(meta))

        return method

    trig_rate, trig_gap, trig_length, trig_seed = _option("rate"), _option("gap"), _option("length"), _option("seed")

    # ------------------------------------------------------------ declarations
    def start(self, meta, children):
        return tuple(children)

    def import_stmt(self, meta, children):
        return ast.Import(children[0].text, self._span(meta))

    def robot(self, meta, children):
        items = children[1:]
        dofs = tuple(x for x in items if isinstance(x, ast.Dof))
        idle = tuple(x for x in items if isinstance(x, ast.Idle))
        return ast.Robot(children[0], dofs, self._span(meta), idle)

    def robot_idle(self, meta, children):
        return ast.Idle(children[0], self._span(meta))

    def dof(self, meta, children):
        name, kind, *opts = children
        rest = rng = filtered = rest_span = None
        for key, value, span in opts:
            if key == "rest":
                rest, rest_span = value, span
            elif key == "range":
                rng = value
            else:
                filtered = value
        return ast.Dof(name, kind.value, rest, rng, filtered, self._span(meta), rest_span)

    def dof_rest(self, meta, children):
        return ("rest", children[0], self._span(meta))

    def dof_range(self, meta, children):
        return ("range", (children[0], children[1]), self._span(meta))

    def dof_filtered(self, meta, children):
        return ("filtered", children[0].value == "filtered", self._span(meta))

    def input_decl(self, meta, children):
        name, *opts = children
        follow = default = None
        for key, value in opts:
            if key == "follow":
                follow = value
            else:
                default = value
        return ast.InputDecl(name, follow, default, self._span(meta))

    def input_follow(self, meta, children):
        return ("follow", children[0])

    def input_default(self, meta, children):
        return ("default", children[0])

    def noise_decl(self, meta, children):
        return ast.NoiseDecl(children[0], children[1] if len(children) > 1 else None, self._span(meta))

    def function_decl(self, meta, children):
        return ast.FunctionDecl(children[0], _expr(children[1]), self._span(meta))

    def action_decl(self, meta, children):
        name, *rest = children
        tempo = rest.pop(0) if rest and isinstance(rest[0], ast.Number) else None
        return ast.ActionDecl(name, tempo, tuple(m for m in rest if m is not None), self._span(meta))

    def action_tempo(self, meta, children):
        return children[0]

    def dof_map(self, meta, children):
        dof, low, high, func = children
        return ast.DofMap(dof, _expr(low), _expr(high), _expr(func), self._span(meta))

    def behaviour_decl(self, meta, children):
        _kw, name, *rest = children
        opts = {"group": None, "rise": None, "fall": None, "filter": None}
        items = []
        for child in rest:
            if isinstance(child, tuple):
                opts[child[0]] = child[1]
            elif child is not None:
                items.append(child)
        return ast.BehaviourDecl(name, opts["group"], opts["rise"], opts["fall"], opts["filter"], tuple(items), self._span(meta))

    def opt_group(self, meta, children):
        return ("group", children[0])

    def opt_rise(self, meta, children):
        return ("rise", children[0])

    def opt_fall(self, meta, children):
        return ("fall", children[0])

    def opt_filter(self, meta, children):
        return ("filter", children[0])

    def weighted(self, meta, children):
        return ast.Weighted(children[0], children[1], self._span(meta))

    def inhibit_decl(self, meta, children):
        return ast.InhibitDecl(children[0], children[1], children[2], self._span(meta))

    def need_decl(self, meta, children):
        name, *opts = children
        o = dict(opt for opt in opts if opt is not None)
        urge, level = o.get("urge", (None, None))
        return ast.NeedDecl(name, o.get("rate"), o.get("decay"), o.get("start"), urge, level, o.get("sated", ()), self._span(meta))

    def need_rate(self, meta, children):
        return ("rate", children[0])

    def need_decay(self, meta, children):
        return ("decay", children[0])

    def need_start(self, meta, children):
        return ("start", children[0])

    def need_urge(self, meta, children):
        return ("urge", (children[0], children[1] if len(children) > 1 else None))

    def need_sated(self, meta, children):
        return ("sated", tuple(children))

    def filter_decl(self, meta, children):
        return ast.FilterDecl(children[0], tuple(children[1:]), self._span(meta))

    def scene_decl(self, meta, children):
        return ast.SceneDecl(children[0], tuple(children[1:]), self._span(meta))

    def event(self, meta, children):
        time, (kind, target, inp, args) = children
        return ast.Event(time, kind, target, inp, tuple(args), self._span(meta))

    def ev_select(self, meta, children):
        return ("select", children[0], None, children[1:])

    def ev_release(self, meta, children):
        return ("release", children[0], None, ())

    def ev_look(self, meta, children):
        return ("look", None, None, children)

    def ev_drive(self, meta, children):
        return ("drive", None, None, children)

    def ev_stop(self, meta, children):
        return ("stop", None, None, ())

    def ev_set(self, meta, children):
        return ("set", None, children[0], (children[1],))

    def ev_tempo(self, meta, children):
        return ("tempo", children[0], None, (children[1],))

    def ev_rest(self, meta, children):
        return ("rest", None, None, ())

    def ev_filter(self, meta, children):
        (what,) = children
        return ("filter", what if isinstance(what, ast.Name) else None, None, ())


# the methods by rule name (the rule's alias where it has one), looked up once
_RULES = {name: f for name, f in vars(ToAst).items() if callable(f) and not name.startswith("_") and name != "root"}
_current = threading.local()  # the ToAst of the parse running in this thread
_DEFAULT = ToAst("<string>")


def _node(conv: ToAst, tree):
    f = _RULES.get(tree.data)
    if f is None:  # no method: a plain tree of converted children, as Lark's Transformer gives
        return Node(tree.data, tree.children, getattr(tree, "depth", 0))
    return f(conv, tree.meta, tree.children)


def convert(conv: ToAst, children: list) -> tuple[list, int]:
    """A new node's children as AST (nodes by their rule's method, tokens as leaves), and the
    node's depth (E106 past MAX_DEPTH): for the lean parser's `Node`s and Lark's `Built`s alike."""
    depth = 0
    out = []
    for c in children:
        if isinstance(c, _TREES):
            if c.depth > depth:
                depth = c.depth
            c = _node(conv, c)
        elif isinstance(c, _TOKENS):
            c = conv.__default_token__(c)
        out.append(c)
    if depth >= MAX_DEPTH:
        raise TooDeep()
    return out, depth + 1


# the node and token classes of the parsers loaded: Lark's join them when its parser is (built_class)
_TREES: tuple[type, ...] = (Node,)
_TOKENS: tuple[type, ...] = (Token,)


@cache
def built_class() -> type:
    """The tree class Lark's parser is loaded with (the fallback path: `dsl/parser.py`): its
    children are already AST, converted as Lark makes each node."""
    global _TREES, _TOKENS
    from animotion.grammar.lark_standalone import Token as LarkToken
    from animotion.grammar.lark_standalone import Tree

    class Built(Tree):
        def __init__(self, data: str, children: list, meta=None):
            if data[0] == "_":  # an inlined rule, spliced into its parent's children: the parent
                super().__init__(data, children, meta)  # converts them, so tokens keep their positions
                self.depth = 0  # never read: a spliced node's children count for the parent
                return
            out, self.depth = convert(getattr(_current, "conv", None) or _DEFAULT, children)
            super().__init__(data, out, meta)

    _TREES, _TOKENS = (Node, Built), (Token, LarkToken)
    return Built


class building:  # noqa: N801 - used as a `with` statement's verb
    """`with building(path, line_offset): grammar().parse(text)` — the nodes made meanwhile
    carry spans in `path`, shifted by `line_offset` lines (outside one: in `<string>`)."""

    def __init__(self, path: str, line_offset: int = 0):
        self.conv = ToAst(path, line_offset)

    def __enter__(self) -> ToAst:
        self.saved = getattr(_current, "conv", None)
        _current.conv = self.conv
        return self.conv

    def __exit__(self, *exc) -> None:
        _current.conv = self.saved
