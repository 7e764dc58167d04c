"""Semantic checks of a resolved Model (E2xx names, E3xx values), and lowering of its expressions.

Every check reports with its own code at the exact span of the offending
part and carries on, so one run finds every problem. The expressions are
lowered here too (name resolution *is* lowering for them); `Checked` keeps
the results for `lower.py`.
"""
from __future__ import annotations

from animotion.diagnostics import DiagnosticBag, Related, Span
from animotion.dsl import ast
from animotion.records import Record
from animotion.runtime import bounds

from .expressions import ExprCompiler, Node, render
from .model import Model
from .names import unknown
from .numbers import check_number

KIND_RANGE = bounds.KIND_RANGE


def dof_limits(dof: ast.Dof) -> tuple[float, float]:
    """The DOF's soft range: the declared `range`, else its kind's."""
    if dof.range is not None and dof.range[0].value < dof.range[1].value:
        return dof.range[0].value, dof.range[1].value
    return KIND_RANGE[dof.kind]


class LoweredMap(Record):
    _fields = ("dof", "low", "high", "func", "texts")
    dof: int
    low: Node
    high: Node
    func: Node
    texts: tuple[str, str, str]

    def __init__(self, dof: int, low: Node, high: Node, func: Node, texts: tuple[str, str, str]):
        self.dof = dof
        self.low = low
        self.high = high
        self.func = func
        self.texts = texts


class Checked(Record):
    _fields = ("exprs", "maps")
    exprs: ExprCompiler
    maps: dict[str, list[LoweredMap]]  # action name -> its tuples

    def __init__(self, exprs: ExprCompiler, maps: dict[str, list[LoweredMap]] | None = None):
        # a field not given starts empty, a fresh one each (the dataclass's default factories)
        self.exprs = exprs
        self.maps = {} if maps is None else maps


def _fmt(x: float) -> str:
    return f"{x:g}"


class Checker:
    def __init__(self, model: Model, bag: DiagnosticBag):
        self.m = model
        self.bag = bag
        self.exprs = ExprCompiler(model, bag)
        self.out = Checked(self.exprs)
        self.dof_index = {name: d for d, name in enumerate(model.dofs)}

    def run(self) -> Checked:
        self.sizes()
        for dof in self.m.dofs.values():
            self.dof(dof)
        for decl in self.m.inputs.values():
            if decl.follow is not None:
                self.positive(decl.follow, "a follow time")
            if decl.default is not None:
                self.number(decl.default, bounds.VALUE, "an input's default")
        for decl in self.m.noises.values():
            if decl.seed is not None:
                self.seed(decl.seed)
        for name in self.m.functions:
            self.exprs.function(name, self.m.functions[name].name.span)
        for action in self.m.actions.values():
            self.action(action)
        for beh in self.m.behaviours.values():
            self.behaviour(beh)
        for inh in self.m.inhibits:
            self.inhibit(inh)
        if self.m.robot is not None:
            self.idle(self.m.robot)
        for need in self.m.needs.values():
            self.need(need)
        for flt in self.m.filters.values():
            if len(flt.gains) not in (7, 8):
                self.bag.error("E309", f"a filter has 7 band gains and an optional DC gain; this one has {len(flt.gains)}", flt.name.span)
            for gain in flt.gains:
                self.number(gain, bounds.GAIN, "a filter gain")
        for scene in self.m.scenes.values():
            self.scene(scene)
        return self.out

    # ------------------------------------------------------------ helpers
    def sizes(self) -> None:
        """The plan's table sizes (Plan.load refuses larger ones), at the first declaration past them."""
        m = self.m
        for what, table in (("DOFs", m.dofs), ("inputs", m.inputs), ("noise tables", m.noises), ("actions", m.actions),
                            ("behaviours", m.behaviours), ("needs", m.needs), ("filters", m.filters), ("scenes", m.scenes)):
            if len(table) > bounds.MAX_NAMES:
                decl = list(table.values())[bounds.MAX_NAMES]
                self.bag.error("E324", f"more than {bounds.MAX_NAMES} {what}", decl.name.span)
        events = [ev for scene in m.scenes.values() for ev in scene.events]
        if len(events) > bounds.MAX_EVENTS:
            self.bag.error("E324", f"more than {bounds.MAX_EVENTS} scene events", events[bounds.MAX_EVENTS].span)

    def number(self, n, bound: bounds.Bound, what: str, low: tuple[str, str] | None = None) -> bool:
        return check_number(self.bag, n, bound, what, low)

    def positive(self, q: ast.Quantity, what: str) -> bool:
        return self.number(q, bounds.DURATION, what, ("E304", f"{what} must be greater than 0"))

    def seed(self, n: ast.Number) -> None:
        if not bounds.is_seed(n.value):
            self.bag.error("E312", "a seed must be a whole number ≥ 0", n.span)

    def lookup(self, table: dict, name: ast.Name, code: str, kind: str):
        decl = table.get(name.text)
        if decl is None and not self.m.is_broken(name.text, kind):
            self.bag.error(code, unknown(kind, name.text, table), name.span)
        return decl

    # ------------------------------------------------------------ declarations
    def dof(self, dof: ast.Dof) -> None:
        lo, hi = KIND_RANGE[dof.kind]
        if dof.range is not None and all(self.number(x, bounds.VALUE, "a range limit") for x in dof.range):
            a, b = dof.range
            span = Span(a.span.path, a.span.line, a.span.col, b.span.end_line, b.span.end_col)
            if not (lo <= a.value < b.value <= hi):
                self.bag.error("E310", f"a range needs {_fmt(lo)} ≤ LO < HI ≤ {_fmt(hi)} for a {dof.kind} DOF", span)
            elif dof.kind == "relative" and not a.value <= 0.0 <= b.value:
                self.bag.error("E323", "a relative DOF's range must contain 0: at 0 the wheel stops, and it must be able to", span)
        if dof.rest is not None:
            if dof.kind == "relative":
                self.bag.error("E308", "a relative DOF rests at 0 (it takes velocities); remove `rest`", dof.rest_span or dof.rest.span)
            elif self.number(dof.rest, bounds.VALUE, "a rest position"):
                rlo, rhi = dof_limits(dof)
                if not rlo <= dof.rest.value <= rhi:
                    self.bag.error("E310", f"rest {_fmt(dof.rest.value)} is outside the DOF's range [{_fmt(rlo)}, {_fmt(rhi)}]", dof.rest.span)

    def action(self, action: ast.ActionDecl) -> None:
        if action.tempo is not None:
            self.number(action.tempo, bounds.TEMPO, "a tempo", ("E303", "a tempo must be greater than 0"))
        seen: dict[str, ast.DofMap] = {}
        lowered: list[LoweredMap] = []
        for m in action.maps:
            dof = self.lookup(self.m.dofs, m.dof, "E205", "DOF")
            if m.dof.text in seen:
                self.bag.error("E218", f"DOF `{m.dof.text}` is mapped twice in this action", m.dof.span,
                               Related(seen[m.dof.text].dof.span, "first mapped here"))
            else:
                seen[m.dof.text] = m
            nodes = [self.exprs.lower(x) for x in (m.low, m.high, m.func)]
            if dof is not None:
                lo, hi = dof_limits(dof)
                for x, node, which in zip((m.low, m.high), nodes, ("LOW", "HIGH")):
                    if node is not None and node.is_const and not lo <= self.exprs.value(node) <= hi:
                        self.bag.error(
                            "E301",
                            f"{which} {_fmt(self.exprs.value(node))} is outside [{_fmt(lo)}, {_fmt(hi)}], the range of {dof.kind} DOF `{dof.name.text}`",
                            x.span,
                        )
            if dof is not None and all(n is not None for n in nodes) and m.dof.text in seen and seen[m.dof.text] is m:
                lowered.append(LoweredMap(self.dof_index[m.dof.text], *nodes, texts=tuple(render(x) for x in (m.low, m.high, m.func))))
        self.out.maps[action.name.text] = lowered

    def behaviour(self, beh: ast.BehaviourDecl) -> None:
        seen: dict[str, ast.Weighted] = {}
        for item in beh.items:
            self.lookup(self.m.actions, item.action, "E206", "action")
            self.number(item.weight, bounds.LEVEL, "a weight", ("E302", "a weight must not be negative"))
            if item.action.text in seen:
                self.bag.error("E219", f"action `{item.action.text}` is listed twice in this behaviour", item.action.span,
                               Related(seen[item.action.text].action.span, "first listed here"))
            seen.setdefault(item.action.text, item)
        if beh.rise is not None:
            self.positive(beh.rise, "a rise time")
        if beh.fall is not None:
            self.positive(beh.fall, "a fall time")
        if beh.filter is not None:
            self.lookup(self.m.filters, beh.filter, "E209", "filter")

    def inhibit(self, inh: ast.InhibitDecl) -> None:
        self.lookup(self.m.behaviours, inh.source, "E210", "behaviour")
        self.lookup(self.m.behaviours, inh.target, "E210", "behaviour")
        self.number(inh.strength, bounds.LEVEL, "an inhibition strength", ("E302", "an inhibition strength must not be negative"))

    def idle(self, robot: ast.Robot) -> None:
        for extra in robot.idle[1:]:
            self.bag.error("E215", "a robot idles in one behaviour; this is a second `idle`", extra.span,
                           Related(robot.idle[0].span, "the first `idle`"))
        if robot.idle:
            self.lookup(self.m.behaviours, robot.idle[0].behaviour, "E210", "behaviour")

    def need(self, need: ast.NeedDecl) -> None:
        if need.rate is None or need.urge is None:
            missing = " and ".join(w for w, v in (("`rate R /s`", need.rate), ("`urge BEHAVIOUR`", need.urge)) if v is None)
            self.bag.error("E320", f"a need must say {missing}: how fast it grows, and what it makes the robot do", need.name.span)
        if need.rate is not None:
            self.number(need.rate, bounds.DRIVE_RATE, "a need's rate", ("E305", "a need's rate must be greater than 0"))
        if need.decay is not None:
            self.number(need.decay, bounds.DRIVE_DECAY, "a need's decay", ("E302", "a need's decay must not be negative"))
        if need.start is not None and self.number(need.start, bounds.VALUE, "a need's start") and not bounds.UNIT.contains(need.start.value):
            self.bag.error("E321", "a need starts between 0 and 1", need.start.span)
        if need.level is not None:
            self.number(need.level, bounds.URGE_LEVEL, "an urge's level",
                        ("E322", "an urge's level must be greater than 0 (0 would select nothing)"))
        for name in ((need.urge,) if need.urge is not None else ()) + need.sated:
            self.lookup(self.m.behaviours, name, "E210", "behaviour")

    def control(self, arg, what: str) -> None:
        """A continuous control's value: a number, or a keyframed curve (one-shot: a
        scene's curve ends; a looping input would need a scene that never ends)."""
        if not isinstance(arg, ast.Keys):
            self.number(arg, bounds.VALUE, what)
        elif arg.loop:
            self.bag.error("E328", "a scene's curve cannot `loop`: write its keys out to the time it should end", arg.span)
        else:
            self.exprs.curve(arg)

    def scene(self, scene: ast.SceneDecl) -> None:
        last: ast.Event | None = None
        for ev in scene.events:
            t = ev.time
            timed = self.number(t, bounds.TIME, "a scene time", ("E313", "a scene time must not be negative"))
            if timed and last is not None and t.value < last.time.value:
                self.bag.error("E307", f"scene times must not decrease: {_fmt(t.value)} s comes after {_fmt(last.time.value)} s",
                               t.span, Related(last.time.span, "the earlier event"))
            last = ev
            if ev.kind in ("select", "release"):
                self.lookup(self.m.behaviours, ev.target, "E210", "behaviour")
                if ev.kind == "select" and ev.args:
                    self.number(ev.args[0], bounds.LEVEL, "a level", ("E302", "a level must not be negative"))
            elif ev.kind == "tempo":
                self.lookup(self.m.actions, ev.target, "E206", "action")
                self.number(ev.args[0], bounds.TEMPO, "a tempo", ("E303", "a tempo must be greater than 0"))
            elif ev.kind in ("look", "drive"):
                for arg in ev.args:
                    self.control(arg, f"a {ev.kind} value")
            elif ev.kind == "set":
                self.control(ev.args[0], "an input value")
                if self.exprs.input_channel(ev.input.name) is None:
                    names = [n for n in self.exprs.inputs.names if "~" not in n]  # not the follow() channels
                    self.bag.error("E211", unknown("input", ev.input.name, names), ev.input.span)
            elif ev.kind == "filter" and ev.target is not None:
                self.lookup(self.m.filters, ev.target, "E209", "filter")


def check(model: Model, bag: DiagnosticBag) -> Checked:
    return Checker(model, bag).run()
