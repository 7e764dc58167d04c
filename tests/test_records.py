"""The classes that left `@dataclass` for `animotion.records` (a lint defined 33 dataclasses at start-up)
keep the dataclass contract: fields, equality, hashing, repr, pattern matching, pickling."""
from __future__ import annotations

import copy
import inspect
import pickle

import numpy as np
import pytest

from animotion import diagnostics
from animotion.compiler import checks, expressions, imports, lint, model, reach
from animotion.diagnostics import Diagnostic, DiagnosticBag, Related, Span
from animotion.dsl import recovery
from animotion.records import Frozen, Record
from animotion.runtime import bounds, commands, events, keyframes, ops

MODULES = (commands, events, ops, bounds, keyframes, reach, lint, recovery, model, imports, checks, expressions,
           diagnostics)
CLASSES = sorted({c for m in MODULES for c in vars(m).values() if inspect.isclass(c) and c.__module__ == m.__name__
                  and issubclass(c, (Frozen, Record))} | {DiagnosticBag}, key=lambda c: c.__qualname__)


def fields_of(cls) -> tuple[str, ...]:
    return cls.__slots__ if issubclass(cls, Frozen) else cls._fields


def test_the_converted_classes_are_all_found():
    names = {c.__name__ for c in CLASSES}
    assert {"Select", "SetFilter", "Event", "EventSpec", "OpSpec", "Bound", "Curve", "Reach", "Rule", "LintContext",
            "Chunk", "Model", "CompileResult", "Loaded", "LoweredMap", "Checked", "TriggerSite", "InputTable",
            "ProgramTable", "DiagnosticBag", "Span", "Related", "Diagnostic"} <= names


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_fields_are_declared_once_in_the_same_order(cls):
    # the field list, the annotations and __init__'s parameters are three spellings of one list
    params = tuple(inspect.signature(cls.__init__).parameters)[1:] if fields_of(cls) else ()
    assert fields_of(cls) == tuple(cls.__annotations__) == params
    assert cls.__match_args__ == fields_of(cls)


def test_frozen_records_are_hashable_values():
    a, b = commands.Select("HAPPY"), commands.Select("HAPPY", 1.0)
    assert a == b and hash(a) == hash(b) and a is not b and a != commands.Select("HAPPY", 0.5)
    assert a != commands.Release("HAPPY") and a != ("HAPPY", 1.0) and commands.Stop() == commands.Stop()
    assert commands.Stop() != commands.Rest() and len({commands.Rest(), commands.Rest(), commands.Reset()}) == 2
    assert repr(a) == "Select(behaviour='HAPPY', level=1.0)" and repr(commands.Stop()) == "Stop()"
    assert repr(bounds.Bound(0, 1)) == "Bound(lo=0, hi=1, unit='', open_lo=False)"
    e = events.Event(1.5, 2, target=3, a=0.25)
    assert (e.time, e.kind, e.target, e.a, e.b, e.derived) == (1.5, 2, 3, 0.25, 0.0, False)
    for x in (a, e, bounds.Bound(0.0, 2.0, "s", True), recovery.Chunk("x", 2)):
        assert pickle.loads(pickle.dumps(x)) == x and copy.deepcopy(x) == x and copy.copy(x) == x
        assert not hasattr(x, "__dict__")
        with pytest.raises(AttributeError):
            x.anything = 1
    with pytest.raises(AttributeError):
        a.level = 0.5
    with pytest.raises(AttributeError):
        del a.level
    with pytest.raises(TypeError):
        commands.Look(0.5)  # both fields are required


def test_diagnostics_are_frozen_values_with_replace():
    span = Span("a.act", 2, 3, 2, 7)
    d = Diagnostic("warning", "W401", "unused", span, (Related(Span.point("b.act"), "defined here"),))
    assert d == Diagnostic("warning", "W401", "unused", Span("a.act", 2, 3, 2, 7), d.related) and hash(d) == hash(d.replace())
    assert repr(span) == "Span(path='a.act', line=2, col=3, end_line=2, end_col=7)" and str(span) == "a.act:2:3"
    moved = d.replace(span=span.replace(path="c.act"), message="still unused")
    assert (moved.span.path, moved.span.line, moved.message, moved.code, moved.related) == ("c.act", 2, "still unused", "W401", d.related)
    assert d.span.path == "a.act"  # the original is unchanged
    assert Diagnostic("error", "E100", "x", span).related == ()
    with pytest.raises(TypeError):
        d.replace(colour="red")
    with pytest.raises(AttributeError):
        d.code = "W402"
    assert pickle.loads(pickle.dumps(d)) == d


def test_pattern_matching_by_position():
    match commands.Drive(0.5, -0.25):
        case commands.Drive(forward, turn):
            assert (forward, turn) == (0.5, -0.25)
        case _:
            raise AssertionError("no match")


def test_a_curve_of_arrays_pickles_and_keeps_its_default_period():
    c = keyframes.Curve(np.array([0.0, 1.0]), np.zeros((2, 4)))
    assert c.period == 0.0
    again = pickle.loads(pickle.dumps(c))
    assert np.array_equal(again.knots, c.knots) and np.array_equal(again.coef, c.coef) and again.period == 0.0


def test_mutable_records_compare_by_value_are_unhashable_and_start_with_fresh_tables():
    m1, m2 = model.Model("a.act"), model.Model("a.act")
    assert m1 == m2 and m1.dofs is not m2.dofs and m1.broken == set() and m1.robot is None
    m1.dofs["X"] = None
    assert m1 != m2 and m2.dofs == {}
    with pytest.raises(TypeError):
        hash(m1)
    shared: dict = {}
    assert model.Model("a.act", dofs=shared).dofs is shared  # a table given is the table kept, even empty
    bag = DiagnosticBag()
    assert bag == DiagnosticBag([]) and bag.items is not DiagnosticBag().items
    assert repr(bag) == "DiagnosticBag(items=[])"
    loaded = imports.Loaded()
    assert loaded.diagnostics == DiagnosticBag() and loaded.modules == [] and loaded.sources == {}
    m1.extra = 1  # instances keep a __dict__, as a dataclass's do
    assert m1.extra == 1
    site = expressions.TriggerSite(None, 3)
    assert (site.rate, site.gap, site.length, site.seed, site.depth, site.shape_text) == (1.0, 0.0, 1.0, 0, 1, "")
    site.seed = 7
    assert site == expressions.TriggerSite(None, 3, seed=7)


def test_a_models_derived_values_are_computed_once_and_again_when_decls_change():
    from animotion.compiler import compile_source
    from animotion.compiler.expressions import declared_triggers, model_triggers

    src = ("robot r {\n    dof A absolute rest 0.5\n}\n"
           "function F = trigger(rsin, rate 0.5 /s)\naction X { (A, 0.2, 0.8, F) }\nbehaviour B { [X, 1.0] }\n")
    m = compile_source(src, "x.act").model
    calls = []
    first = m.derived("k", lambda mm: calls.append(1) or len(mm.decls))
    assert m.derived("k", lambda mm: calls.append(1) or -1) == first and calls == [1]
    m.decls.append(m.decls[0])  # the model grew: computed again
    assert m.derived("k", lambda mm: calls.append(1) or len(mm.decls)) == first + 1 and calls == [1, 1]
    assert model_triggers(m) == list(declared_triggers(m.decls)) and len(model_triggers(m)) == 1
    fresh = compile_source(src, "x.act").model
    fresh.decls.append(fresh.decls[0])
    assert m == fresh  # the cached values are no fields: equality ignores them
