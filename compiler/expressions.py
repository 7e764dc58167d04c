"""FUNCTION / LOW / HIGH expressions → register programs over a time array.

Two stages, as in numexpr's compiler:

1. `ExprCompiler.lower(expr)` resolves names and builds a hash-consed DAG of
   `Node`s (so equal sub-expressions are one node): bare periodic built-ins,
   noise tables and functions are applied to `t`; user functions are inlined
   by substituting the argument for `t`; constant sub-expressions fold with
   the very kernels of `runtime/ops.py`, so folding and running agree.
2. `ProgramTable.add(node)` emits the DAG in post order as rows
   ``(op, dst, a, b, c)``, one register per node; identical programs are
   stored once, so each distinct function is evaluated once per frame.

Nothing is ever `eval`ed: only ops of the registry can be emitted.
"""
from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from animotion.diagnostics import DiagnosticBag, Related, Span
from animotion.dsl import ast
from animotion.records import Record
from animotion.runtime import bounds
from animotion.runtime.keyframes import Curve, fit
from animotion.runtime.ops import CALLABLE, OP_INDEX, OPS, PERIODIC
from animotion.runtime.plan import BUILTIN_INPUTS

from .model import Model
from .names import unknown
from .numbers import check_number

DEFAULT_INPUT = (0.0, 0.25)  # default value, follow seconds of a declared input


class Node:
    """One interned DAG node: `op` from the registry, an immediate operand, argument nodes."""

    __slots__ = ("op", "imm", "args")

    def __init__(self, op: str, imm, args: tuple["Node", ...]):
        self.op, self.imm, self.args = op, imm, args

    @property
    def is_const(self) -> bool:
        return self.op == "const"

    def __repr__(self) -> str:
        inner = ", ".join(map(repr, self.args))
        return f"{self.op}[{self.imm}]({inner})" if self.imm is not None else f"{self.op}({inner})"


class TriggerSite(Record):
    """One `trigger(...)` written in the source (shared by every use of its function)."""

    _fields = ("span", "ordinal", "shape", "shape_text", "rate", "gap", "length", "seed", "depth")
    span: Span
    ordinal: int  # 1-based, in source order: the default seed
    shape: Node | None
    shape_text: str
    rate: float
    gap: float
    length: float
    seed: int
    depth: int  # 1 + how deep the triggers inside its shape nest

    def __init__(
        self,
        span: Span,
        ordinal: int,
        shape: Node | None = None,
        shape_text: str = "",
        rate: float = 1.0,
        gap: float = 0.0,
        length: float = 1.0,
        seed: int = 0,
        depth: int = 1,
    ):
        self.span = span
        self.ordinal = ordinal
        self.shape = shape
        self.shape_text = shape_text
        self.rate = rate
        self.gap = gap
        self.length = length
        self.seed = seed
        self.depth = depth


class InputTable(Record):
    _fields = ("names", "default", "follow", "source")
    names: list[str]
    default: list[float]
    follow: list[float]
    source: list[int]

    def __init__(
        self,
        names: list[str] | None = None,
        default: list[float] | None = None,
        follow: list[float] | None = None,
        source: list[int] | None = None,
    ):
        # a field not given starts empty, a fresh one each (the dataclass's default factories)
        self.names = [] if names is None else names
        self.default = [] if default is None else default
        self.follow = [] if follow is None else follow
        self.source = [] if source is None else source

    def add(self, name: str, default: float, follow: float, source: int = -1) -> int:
        self.names.append(name)
        self.default.append(default)
        self.follow.append(follow)
        self.source.append(source)
        return len(self.names) - 1


def render(e: ast.Expr, parent: int = 0) -> str:
    """The expression as source text, with only the parentheses it needs."""
    prec = {"add": 1, "sub": 1, "mul": 2, "div": 2}
    sym = {"add": "+", "sub": "-", "mul": "*", "div": "/"}
    if isinstance(e, ast.Number):
        text = repr(e.value)
        return text[:-2] if text.endswith(".0") else text
    if isinstance(e, ast.Time):
        return "t"
    if isinstance(e, ast.InputRef):
        return e.name
    if isinstance(e, ast.NameRef):
        return e.name.text
    if isinstance(e, ast.Unary):
        return "-" + render(e.operand, 3)
    if isinstance(e, ast.Binary):
        p = prec[e.op]
        text = f"{render(e.left, p)} {sym[e.op]} {render(e.right, p + 1)}"
        return f"({text})" if p < parent else text
    if isinstance(e, ast.Call):
        return f"{e.func.text}(" + ", ".join(render(a) for a in e.args) + ")"
    if isinstance(e, ast.Follow):
        return f"follow({e.input.name}, {e.time.value:g} s)"
    if isinstance(e, ast.Trigger):
        opts = ", ".join(_render_option(o) for o in e.options)
        return f"trigger({render(e.shape)}" + (f", {opts})" if opts else ")")
    if isinstance(e, ast.Keys):
        keys = [f"{render(k.time)}: {render(k.value)}" + (" ease" if k.ease else "") for k in e.keys]
        return "keys(" + ", ".join(keys + (["loop"] if e.loop else [])) + ")"
    raise TypeError(type(e).__name__)


def _render_option(o: ast.TriggerOption) -> str:
    if o.key == "rate":
        return f"rate {o.value.value:g} /s"
    if o.key == "seed":
        return f"seed {o.value.value:g}"
    return f"{o.key} {o.value.value:g} s"


def declared_triggers(decls) -> Iterator[ast.Trigger]:
    """Every trigger written in function bodies and action mappings of `decls`, once
    each, in source order: the order that numbers trigger sites (and their seeds)."""
    seen: set = set()
    for decl in decls:
        if isinstance(decl, ast.FunctionDecl):
            exprs = [decl.body]
        elif isinstance(decl, ast.ActionDecl):
            exprs = [x for m in decl.maps for x in (m.low, m.high, m.func)]
        else:
            continue
        for e in exprs:
            for trig in iter_triggers(e):
                if trig.span not in seen:
                    seen.add(trig.span)
                    yield trig


def model_triggers(model: Model) -> list[ast.Trigger]:
    """`declared_triggers(model.decls)`, walked once per model: a compile numbers trigger
    sites with it and lint's rules ask again (Lowered, W406, W410)."""
    return model.derived("triggers", lambda m: list(declared_triggers(m.decls)))


def children(e: ast.Expr) -> list[ast.Expr]:
    """The sub-expressions of `e`, left to right."""
    if isinstance(e, ast.Unary):
        return [e.operand]
    if isinstance(e, ast.Binary):
        return [e.left, e.right]
    if isinstance(e, ast.Call):
        return list(e.args)
    if isinstance(e, ast.Trigger):
        return [e.shape]
    return []


def walk(e: ast.Expr) -> Iterator[ast.Expr]:
    """Every node of `e`, pre-order, left to right (`children` inlined: lint walks every expression)."""
    stack = [e]
    pop, push = stack.pop, stack.append
    while stack:
        node = pop()
        yield node
        if isinstance(node, ast.Binary):
            push(node.right)
            push(node.left)
        elif isinstance(node, ast.Call):
            stack.extend(reversed(node.args))
        elif isinstance(node, ast.Unary):
            push(node.operand)
        elif isinstance(node, ast.Trigger):
            push(node.shape)


def iter_triggers(e: ast.Expr) -> Iterator[ast.Trigger]:
    """Every Trigger node of `e`, in source order (pre-order, left to right)."""
    trigger = ast.Trigger
    return (node for node in walk(e) if type(node) is trigger)


class ExprCompiler:
    """Resolves and lowers expressions of one Model; reports into `bag`."""

    def __init__(self, model: Model, bag: DiagnosticBag):
        self.model = model
        self.bag = bag
        self._interned: dict[tuple, Node] = {}
        self.time = self._node("time", None, ())
        self._fn: dict[str, Node | None] = {}
        self._in_progress: list[str] = []
        self.inputs = InputTable()
        self._input_index: dict[str, int] = {}
        self._derived: dict[tuple[int, float], int] = {}
        self.noise_index = {name: k for k, name in enumerate(model.noises)}
        self._declare_inputs()
        self.sites: dict[Span, TriggerSite] = {}
        self._number_sites()
        self.curves: list[Curve] = []  # keyframed curves, each stored once
        self._curve_index: dict[tuple, int] = {}
        self._keys_done: dict[Span, int | None] = {}

    # ------------------------------------------------------------ tables
    def _declare_inputs(self) -> None:
        declared = self.model.inputs
        for name, (default, follow) in BUILTIN_INPUTS.items():
            self._input_index[name] = self.inputs.add(name, default, follow)
        for name, decl in declared.items():
            if name in BUILTIN_INPUTS:  # an `input` statement on a built-in changes its settings
                i = self._input_index[name]
            else:
                i = self._input_index[name] = self.inputs.add(name, *DEFAULT_INPUT)
            if decl.default is not None:
                self.inputs.default[i] = decl.default.value
            if decl.follow is not None:
                self.inputs.follow[i] = decl.follow.value

    def input_channel(self, name: str) -> int | None:
        return self._input_index.get(name)

    def _number_sites(self) -> None:
        for n, trig in enumerate(model_triggers(self.model), start=1):
            self.sites[trig.span] = TriggerSite(trig.span, n)

    # ------------------------------------------------------------ nodes
    def _node(self, op: str, imm, args: tuple[Node, ...]) -> Node:
        key = (op, imm, tuple(id(a) for a in args))
        node = self._interned.get(key)
        if node is None:
            node = self._interned[key] = Node(op, imm, args)
        return node

    def const(self, value: float) -> Node:
        return self._node("const", float(value).hex(), ())

    def apply(self, op: str, *args: Node) -> Node:
        """A registry op on `args`, folded when every argument is a constant."""
        if all(a.is_const for a in args) and OPS[OP_INDEX[op]].fn is not None:
            with np.errstate(all="ignore"):
                value = OPS[OP_INDEX[op]].fn(*(np.float64(float.fromhex(a.imm)) for a in args))
            return self.const(float(value))
        return self._node(op, None, args)

    @staticmethod
    def value(node: Node) -> float:
        return float.fromhex(node.imm)

    def substitute(self, node: Node, t: Node) -> Node:
        """`node` with `t` put in place of the time variable (iterative: no recursion limit)."""
        if t is self.time:
            return node
        done: dict[int, Node] = {}
        stack = [(node, False)]
        while stack:
            n, ready = stack.pop()
            if id(n) in done:
                continue
            if n is self.time:
                done[id(n)] = t
            elif not n.args:
                done[id(n)] = n
            elif not ready:
                stack.append((n, True))
                stack.extend((a, False) for a in n.args if id(a) not in done)
            else:
                args = tuple(done[id(a)] for a in n.args)
                done[id(n)] = self._node(n.op, n.imm, args) if n.op in ("noise", "trigger", "keys") else self.apply(n.op, *args)
        return done[id(node)]

    # ------------------------------------------------------------ lowering
    def lower(self, e: ast.Expr) -> Node | None:
        """The DAG of `e`, or None after reporting why it cannot be compiled."""
        try:
            return self._lower(e)
        except RecursionError:
            self.bag.error("E106", "expression nested too deeply", e.span)
            return None

    def function(self, name: str, use: Span) -> Node | None:
        if name in self._fn:
            return self._fn[name]
        if name in self._in_progress:
            chain = " → ".join(self._in_progress[self._in_progress.index(name):] + [name])
            self.bag.error("E217", f"function `{name}` is defined in terms of itself ({chain})", use)
            return None
        self._in_progress.append(name)
        try:
            node = self.lower(self.model.functions[name].body)
        finally:
            self._in_progress.pop()
        self._fn[name] = node
        return node

    def _known_callables(self) -> list[str]:
        return [*self.model.functions, *self.model.noises, *CALLABLE]

    def _lower(self, e: ast.Expr) -> Node | None:
        bag = self.bag
        if isinstance(e, ast.Number):
            if not math.isfinite(e.value):
                bag.error("E316", "number is too large", e.span)
                return None
            return self.const(e.value)
        if isinstance(e, ast.Time):
            return self.time
        if isinstance(e, ast.InputRef):
            ch = self.input_channel(e.name)
            if ch is None:
                bag.error("E211", unknown("input", e.name, self._input_index), e.span)
                return None
            return self._node("input", ch, ())
        if isinstance(e, ast.Unary):
            x = self._lower(e.operand)
            return None if x is None else self._checked(self.apply(e.op, x), e.span, x)
        if isinstance(e, ast.Binary):
            a, b = self._lower(e.left), self._lower(e.right)
            return None if a is None or b is None else self._checked(self.apply(e.op, a, b), e.span, a, b)
        if isinstance(e, ast.NameRef):
            return self._bare(e.name)
        if isinstance(e, ast.Call):
            return self._call(e)
        if isinstance(e, ast.Follow):
            return self._follow(e)
        if isinstance(e, ast.Trigger):
            return self._trigger(e)
        if isinstance(e, ast.Keys):
            k = self.curve(e)
            return None if k is None else self._node("keys", k, (self.time,))
        raise TypeError(type(e).__name__)

    def curve(self, e: ast.Keys) -> int | None:
        """The index of `e`'s fitted curve, or None after reporting why it has none."""
        if e.span in self._keys_done:  # a function used twice is checked once
            return self._keys_done[e.span]
        k = self._keys_done[e.span] = self._fit(e)
        return k

    def _fit(self, e: ast.Keys) -> int | None:
        bag, ok = self.bag, True
        if len(e.keys) < bounds.MIN_KEYS:
            bag.error("E325", "a keyframed curve needs at least 2 keys, e.g. `keys(0: 0, 1: 1)`", e.span)
            return None
        for key in e.keys:
            ok &= check_number(bag, key.time, bounds.KEY_TIME, "a key's time", ("E313", "a key's time must not be negative"))
            ok &= check_number(bag, key.value, bounds.VALUE, "a key's value")
        if not ok:
            return None
        for prev, key in zip(e.keys, e.keys[1:]):
            if key.time.value == prev.time.value:
                bag.error("E326", f"two keys at time {key.time.value:g}: each key needs its own time", key.time.span,
                          Related(prev.time.span, "the first key at that time"))
                ok = False
            elif key.time.value < prev.time.value:
                bag.error("E326", f"key times must increase: {key.time.value:g} comes after {prev.time.value:g}",
                          key.time.span, Related(prev.time.span, "the earlier key"))
                ok = False
        if ok and e.loop and e.keys[-1].value.value != e.keys[0].value.value:
            bag.error("E327", f"a looping curve ends where it starts: its last key's value is {e.keys[-1].value.value:g},"
                      f" its first's {e.keys[0].value.value:g}", e.keys[-1].value.span,
                      Related(e.keys[0].value.span, "the first key"))
            ok = False
        if not ok:
            return None
        curve = fit([k.time.value for k in e.keys], [k.value.value for k in e.keys], [k.ease for k in e.keys], e.loop)
        if not np.isfinite(curve.coef).all():  # keys so close together that the cubic overflows
            bag.error("E316", "these keys are too close together for their values: the curve is not finite", e.span)
            return None
        if curve.key() not in self._curve_index:
            self._curve_index[curve.key()] = len(self.curves)
            self.curves.append(curve)
        return self._curve_index[curve.key()]

    def _checked(self, node: Node, span: Span, *args: Node) -> Node | None:
        if node.is_const and not math.isfinite(self.value(node)):
            if all(a.is_const and math.isfinite(self.value(a)) for a in args):
                self.bag.error("E316", "this constant expression is not a finite number", span)
            return None
        return node

    def _bare(self, name: ast.Name) -> Node | None:
        text = name.text
        if text in self.model.functions:
            return self.function(text, name.span)
        if text in self.noise_index:
            return self._node("noise", self.noise_index[text], (self.time,))
        if text in PERIODIC:
            return self.apply(text, self.time)
        if self.model.is_broken(text, "function", "noise", "input"):
            return None  # its definition has a syntax error, reported already
        if text in CALLABLE:
            n = CALLABLE[text]
            self.bag.error(
                "E216",
                f"`{text}` takes {n} argument{'s' if n > 1 else ''}; only rsin, rcos, sin, cos, noise tables"
                " and functions may be used bare (meaning f(t))",
                name.span,
            )
            return None
        self.bag.error("E207", unknown("function", text, self._known_callables()), name.span)
        return None

    def _call(self, e: ast.Call) -> Node | None:
        text = e.func.text
        if text in CALLABLE:
            arity = CALLABLE[text]
        elif text in self.model.functions or text in self.noise_index:
            arity = 1
        elif self.model.is_broken(text, "function", "noise", "input"):
            return None
        else:
            self.bag.error("E208", unknown("function", text, self._known_callables()), e.func.span)
            return None
        if len(e.args) != arity:
            self.bag.error(
                "E216", f"`{text}` takes {arity} argument{'s' if arity > 1 else ''}, not {len(e.args)}", e.span
            )
            return None
        args = [self._lower(a) for a in e.args]
        if any(a is None for a in args):
            return None
        if text in CALLABLE:
            return self._checked(self.apply(text, *args), e.span, *args)
        if text in self.noise_index:
            return self._node("noise", self.noise_index[text], (args[0],))
        body = self.function(text, e.func.span)
        return None if body is None else self.substitute(body, args[0])

    def _follow(self, e: ast.Follow) -> Node | None:
        src = self.input_channel(e.input.name)
        if src is None:
            self.bag.error("E211", unknown("input", e.input.name, self._input_index), e.input.span)
            return None
        if not check_number(self.bag, e.time, bounds.DURATION, "a follow time", ("E304", "a follow time must be greater than 0")):
            return None
        key = (src, e.time.value)
        if key not in self._derived:
            name = f"{e.input.name}~{e.time.value:g}s"
            self._derived[key] = self.inputs.add(name, self.inputs.default[src], e.time.value, src)
            self._input_index.setdefault(name, self._derived[key])
        return self._node("input", self._derived[key], ())

    def _trigger(self, e: ast.Trigger) -> Node | None:
        site = self.sites.get(e.span)
        if site is None:  # not reached by the numbering pass (cannot happen for declared code)
            site = self.sites[e.span] = TriggerSite(e.span, len(self.sites) + 1)
        if site.shape is None and not self._trigger_options(e, site):
            return None
        if site.shape is None:
            shape = self._lower(e.shape)
            if shape is None:
                return None
            site.depth = 1 + self._trigger_depth(shape)
            if site.depth > bounds.MAX_TRIGGER_NESTING:
                self.bag.error("E324", f"triggers nest more than {bounds.MAX_TRIGGER_NESTING} deep here", e.span)
                return None
            site.shape, site.shape_text = shape, render(e.shape)
        return self._node("trigger", site.ordinal - 1, (self.time,))

    def _trigger_depth(self, node: Node) -> int:
        """How deep the triggers used by `node` nest (0: none)."""
        by_ordinal = {s.ordinal - 1: s for s in self.sites.values()}
        depth, seen, stack = 0, set(), [node]
        while stack:
            n = stack.pop()
            if id(n) in seen:
                continue
            seen.add(id(n))
            if n.op == "trigger":
                depth = max(depth, by_ordinal[n.imm].depth)
            stack.extend(n.args)
        return depth

    def _trigger_options(self, e: ast.Trigger, site: TriggerSite) -> bool:
        seen: dict[str, ast.TriggerOption] = {}
        ok = True
        for opt in e.options:
            if opt.key in seen:
                self.bag.error("E311", f"`{opt.key}` is given twice", opt.span)
                ok = False
            seen[opt.key] = opt
        for key in ("rate", "length"):
            if key not in seen:
                self.bag.error("E311", f"trigger needs a `{key}` (e.g. `trigger(rcos, rate 0.3 /s, gap 2 s, length 0.25 s)`)", e.span)
                ok = False
        checks = {  # option: (bound, what, code and message below it)
            "rate": (bounds.TRIGGER_RATE, "a trigger's rate", ("E305", "a rate must be greater than 0")),
            "length": (bounds.DURATION, "a trigger length", ("E304", "a trigger length must be greater than 0")),
            "gap": (bounds.GAP, "a trigger's gap", ("E306", "a gap must not be negative")),
        }
        for key, (bound, what, low) in checks.items():
            if key in seen and not check_number(self.bag, seen[key].value, bound, what, low):
                ok = False
        if "seed" in seen and not bounds.is_seed(seen["seed"].value.value):
            self.bag.error("E312", "a seed must be a whole number ≥ 0", seen["seed"].value.span)
            ok = False
        if ok:
            site.rate = seen["rate"].value.value
            site.length = seen["length"].value.value
            site.gap = seen["gap"].value.value if "gap" in seen else 0.0
            site.seed = int(seen["seed"].value.value) if "seed" in seen else site.ordinal
        return ok


class ProgramTable(Record):
    """The plan's code, constant pool and program table, deduplicated by content."""

    _fields = ("rows", "consts", "start", "length", "nreg", "out", "text", "_const_index", "_by_content")
    rows: list[tuple[int, int, int, int, int]]
    consts: list[float]
    start: list[int]
    length: list[int]
    nreg: list[int]
    out: list[int]
    text: list[str]
    _const_index: dict[str, int]
    _by_content: dict[tuple, int]

    def __init__(
        self,
        rows: list[tuple[int, int, int, int, int]] | None = None,
        consts: list[float] | None = None,
        start: list[int] | None = None,
        length: list[int] | None = None,
        nreg: list[int] | None = None,
        out: list[int] | None = None,
        text: list[str] | None = None,
        _const_index: dict[str, int] | None = None,
        _by_content: dict[tuple, int] | None = None,
    ):
        # a field not given starts empty, a fresh one each (the dataclass's default factories)
        self.rows = [] if rows is None else rows
        self.consts = [] if consts is None else consts
        self.start = [] if start is None else start
        self.length = [] if length is None else length
        self.nreg = [] if nreg is None else nreg
        self.out = [] if out is None else out
        self.text = [] if text is None else text
        self._const_index = {} if _const_index is None else _const_index
        self._by_content = {} if _by_content is None else _by_content
        self._by_root: dict[int, tuple[Node, int]] = {}  # id(root) -> (root, index): nodes are interned,
        # so a root added again (a LOW of 0.2, a shared FUNCTION) is its program again, found without a walk

    def _const(self, imm: str) -> int:
        if imm not in self._const_index:
            self._const_index[imm] = len(self.consts)
            self.consts.append(float.fromhex(imm))
        return self._const_index[imm]

    def add(self, root: Node, text: str) -> int:
        """Emit the program computing `root`; returns its index (an existing one if identical)."""
        known = self._by_root.get(id(root))
        if known is not None and known[0] is root:
            return known[1]
        p = self._add(root, text)
        self._by_root[id(root)] = (root, p)
        return p

    def _add(self, root: Node, text: str) -> int:
        reg: dict[int, int] = {}
        rows: list[tuple[int, int, int, int, int]] = []
        stack = [(root, False)]
        while stack:  # iterative post order
            node, ready = stack.pop()
            if id(node) in reg:
                continue
            if not ready and node.args:
                stack.append((node, True))
                stack.extend((a, False) for a in reversed(node.args) if id(a) not in reg)
                continue
            dst = len(rows)
            op = OP_INDEX[node.op]
            argregs = [reg[id(a)] for a in node.args]
            if node.op == "const":
                row = (op, dst, self._const(node.imm), 0, 0)
            elif node.op == "time":
                row = (op, dst, 0, 0, 0)
            elif node.op == "input":
                row = (op, dst, node.imm, 0, 0)
            elif node.op in ("noise", "trigger", "keys"):
                row = (op, dst, node.imm, argregs[0], 0)
            else:
                padded = argregs + [0] * (3 - len(argregs))
                row = (op, dst, *padded)
            rows.append(row)
            reg[id(node)] = dst
        key = tuple(rows)
        if key in self._by_content:
            return self._by_content[key]
        p = len(self.start)
        self.start.append(len(self.rows))
        self.length.append(len(rows))
        self.nreg.append(len(rows))
        self.out.append(reg[id(root)])
        self.text.append(text)
        self.rows.extend(rows)
        self._by_content[key] = p
        return p
