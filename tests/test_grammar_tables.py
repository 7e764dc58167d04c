"""The committed parser tables are what a strict build of act.lark gives, and they are what runs,
loaded by the committed standalone runtime that Lark's own generator writes."""
from __future__ import annotations

from pathlib import Path

import lark
import pytest

from animotion.dsl import parser
from animotion.grammar import act_tables, lark_standalone, tables

LIBRARY = Path(__file__).resolve().parent.parent / "library"


@pytest.fixture
def fresh_grammar():
    parser.grammar.cache_clear()
    parser._vocabulary.cache_clear()
    yield
    parser.grammar.cache_clear()
    parser._vocabulary.cache_clear()


def test_regenerating_the_tables_gives_the_committed_file():
    # this is also where the strict build (interegular's collision check) runs
    committed = tables.tables_path().read_text(encoding="utf-8")
    assert tables.render() == committed, "grammar/act_tables.py is stale: run `python -m animotion.grammar.tables`"


def test_regenerating_the_standalone_runtime_gives_the_committed_file():
    committed = tables.generated_path("lark_standalone.py").read_text(encoding="utf-8")
    assert tables.render_runtime() == committed, "grammar/lark_standalone.py is stale: run `python -m animotion.grammar.tables`"
    assert lark_standalone.__version__ == act_tables.LARK_VERSION == lark.__version__


def test_the_parser_is_the_standalone_runtime_not_the_lark_package(fresh_grammar):
    g = parser.grammar()
    assert isinstance(g, lark_standalone.Lark) and not isinstance(g, lark.Lark)
    # its errors are the runtime's classes, which the syntax messages catch
    with pytest.raises(lark_standalone.UnexpectedInput):
        g.parse("robot {")


def test_the_canonical_numbering_does_not_depend_on_the_build():
    # Lark numbers states by object identity; two builds in one process differ before canonicalisation
    from lark.grammar import Rule
    from lark.lexer import TerminalDef

    a = tables.build_strict().memo_serialize([TerminalDef, Rule])[0]["parser"]["parser"]
    b = tables.build_strict().memo_serialize([TerminalDef, Rule])[0]["parser"]["parser"]
    assert tables.canonical_table(a) == tables.canonical_table(b)
    assert len(tables.canonical_table(a)["states"]) == len(a["states"])


def test_the_parser_loads_from_the_tables_without_building(fresh_grammar, monkeypatch):
    def no_build(*a, **k):
        raise AssertionError("built the grammar although the tables are current")

    monkeypatch.setattr(tables, "build_strict", no_build)
    g = parser.grammar()
    assert g.options.parser == "lalr" and g.options.propagate_positions and g.options.maybe_placeholders


def test_stale_tables_fall_back_to_the_grammar(fresh_grammar, monkeypatch):
    built = []
    real = tables.build_strict
    monkeypatch.setattr(tables, "build_strict", lambda text=None: built.append(1) or real(text))
    monkeypatch.setattr(act_tables, "GRAMMAR", act_tables.GRAMMAR + "// edited\n")
    parser.grammar()
    assert built == [1]
    parser.grammar.cache_clear()
    monkeypatch.setattr(act_tables, "GRAMMAR", tables.grammar_text())
    monkeypatch.setattr(act_tables, "LARK_VERSION", "0.0.0")
    parser.grammar()
    assert built == [1, 1]


@pytest.mark.parametrize("name", ["pet.act", "lamp.act"])
def test_loaded_and_built_parsers_give_the_same_trees(name):
    text = (LIBRARY / name).read_text(encoding="utf-8")
    loaded = lark_standalone.Lark._load_from_dict(act_tables.DATA, act_tables.MEMO)
    built = tables.build_strict()  # the lark package's own parser
    assert loaded.parse(text) == built.parse(text)
    # and the same terminals, which the syntax messages name
    def terms(g):
        return [(t.name, type(t.pattern).__name__, t.pattern.value, sorted(t.pattern.flags), t.priority) for t in g.terminals]

    assert terms(loaded) == terms(built)


def test_the_runtime_sets_up_its_logger_at_first_use_as_lark_does():
    import logging

    lark_standalone.logger.debug("not shown")  # the first use: set up, then logged (below CRITICAL: dropped)
    assert lark_standalone.logger is logging.getLogger("lark")
    assert lark_standalone.logger.level == logging.CRITICAL and lark_standalone.logger.handlers
