"""The lean parser (`dsl/lalr.py`) gives exactly the AST of Lark's parser, and fails where it fails.

Lark's parser, loaded from the committed tables with our `Built` trees, is the
reference: every library, example and test program, generated programs, and
mutations of them are parsed both ways. The ASTs are compared by `repr`, which
includes every node's span (file, lines and columns), so positions count too.
"""
from __future__ import annotations

import random
import re
import sys
from pathlib import Path

import pytest

from animotion.dsl import lalr, parser
from animotion.dsl.source import normalize_newlines
from animotion.dsl.transform import TooDeep, building
from animotion.grammar import act_lean, lark_standalone, tables

from conftest import PAPER

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
PROGRAMS = sorted(p for folder in ("library", "examples", "tests") for p in (ROOT / folder).rglob("*.act"))


def both(text: str, path: str = "t.act") -> tuple[object, object]:
    """(Lark's result, the lean parser's): an AST's repr, or the kind of failure."""
    text = normalize_newlines(text)

    def run(parse):
        try:
            with building(path) as conv:
                return repr(conv.root(parse(conv)))
        except lark_standalone.UnexpectedInput:
            return "syntax error"
        except lalr.Unparsed:
            return "syntax error"
        except TooDeep:
            return "too deep"

    return run(lambda conv: parser.grammar().parse(text)), run(lambda conv: lalr.lean().parse(text, conv))


def test_the_corpus_is_large_enough_to_mean_something():
    assert len(PROGRAMS) >= 10
    assert sum(len(p.read_text(encoding="utf-8")) for p in PROGRAMS) > 30_000


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_program_parses_to_the_same_ast(path):
    lark, lean = both(path.read_text(encoding="utf-8"), str(path))
    assert lark == lean
    assert lark not in ("syntax error", "too deep")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_generated_programs_parse_to_the_same_ast(seed):
    import compile as bench  # benchmarks/compile.py: 1000 actions, 100 behaviours, 12 DOFs

    lark, lean = both(bench.generate(seed))
    assert lark == lean and lark.startswith("(")


CASES = {
    "the paper's example": PAPER,
    "empty": "",
    "comments only": "# nothing\n   # at all\n",
    "no final newline": "robot r { dof A absolute }",
    "signed and unsigned numbers": "robot r { dof A absolute range (-1, 1) rest -0.5 }\n"
                                   "function f = 1 - -2 * (t - 1)\nfunction g = -t\n",
    "durations and rates": "action A 2 s { (A, 0, 1, rsin(t * 2)) }\nbehaviour B { A 0.5 } rise 5 ms fall 2/s\n",
    "names of several words": "robot big robot { dof left  ear absolute dof right\tear relative }\n",
    "quoted names and inputs": 'input gaze.x default 0.5\naction "wave hello" { (A, 0, gaze.x, t) }\n',
    "keywords inside names": "robot rest robot { dof actions absolute }\n",
    "non-ASCII in comments and strings": 'action "ça va" { (A, 0, 1, t) } # é ü 中\n',
    "tabs and blank lines": "\n\n\trobot r {\n\n\t\tdof A absolute\n\t}\n\n",
}


@pytest.mark.parametrize("name", CASES)
def test_tricky_inputs_parse_alike(name):
    lark, lean = both(CASES[name])
    assert lark == lean


def test_errors_are_errors_on_both_paths():
    for bad in ("robot {", "robot r { dof A sideways 1 }", "action A { (A, 0, 1) }", "function = 1", ")",
                "robot r { dof A absolute } é", "action A { (A, 0, 1, t) } }", '"unterminated'):
        assert both(bad) == ("syntax error", "syntax error"), bad


@pytest.fixture
def deep_repr():
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(20_000)  # the repr of a tree MAX_DEPTH deep
    yield
    sys.setrecursionlimit(limit)


def test_nesting_is_bounded_alike_on_both_paths(deep_repr):
    from animotion.dsl.transform import MAX_DEPTH

    # the last depth allowed and the first refused (the file's and the statement's levels count)
    assert both("function f = " + "-" * (MAX_DEPTH - 2) + "t\n")[0].startswith("(FunctionDecl")
    for depth in (MAX_DEPTH - 2, MAX_DEPTH - 1, 3000):
        lark, lean = both("function f = " + "-" * depth + "t\n")
        assert lark == lean
    assert lean == "too deep"
    # parentheses pass their child up: they do not nest the tree
    lark, lean = both("function f = " + "(" * 600 + "t" + ")" * 600 + "\n")
    assert lark == lean and lark.startswith("(FunctionDecl")


def tokens_of(text: str) -> list[str]:
    return [str(t) for t in parser.grammar().lex(text)]


@pytest.mark.parametrize("seed", range(4))
def test_mutated_programs_give_the_same_ast_or_both_fail(seed):
    # each mutation drops, repeats or swaps a token of a real program, or glues two together:
    # valid results must be identical, invalid ones refused by both
    rng = random.Random(seed)
    sources = [p.read_text(encoding="utf-8") for p in PROGRAMS if p.stat().st_size < 20_000]
    outcomes = {"same ast": 0, "both refused": 0}
    for _ in range(60):
        toks = tokens_of(normalize_newlines(rng.choice(sources)))
        i = rng.randrange(len(toks))
        j = rng.randrange(len(toks))
        op = rng.choice(["drop", "repeat", "swap", "glue"])
        if op == "drop":
            del toks[i]
        elif op == "repeat":
            toks.insert(i, toks[j])
        elif op == "swap":
            toks[i], toks[j] = toks[j], toks[i]
        sep = "" if op == "glue" and rng.random() < 0.5 else " "
        text = " ".join(toks[:i]) + sep + " ".join(toks[i:])
        lark, lean = both(text)
        assert lark == lean, (op, text[:200])
        outcomes["both refused" if lark == "syntax error" else "same ast"] += 1
    assert outcomes["same ast"] > 0 and outcomes["both refused"] > 0, outcomes


def test_first_characters_cover_every_token_lark_makes():
    # the scanner tries only the terminals that can start with a token's first character:
    # each terminal's set must hold the first character of every token of it in the corpus
    firsts = {name: set(first) for name, _regexp, first in act_lean.TERMINALS}
    import compile as bench

    seen = 0
    for text in [p.read_text(encoding="utf-8") for p in PROGRAMS] + [PAPER, bench.generate(0)]:
        for tok in parser.grammar().lex(normalize_newlines(text)):
            assert tok[0] in firsts[tok.type] or (tok[0] >= "\x80" and lalr.OTHER in firsts[tok.type])
            seen += 1
    assert seen > 10_000


@pytest.mark.parametrize(("pattern", "expected"), [
    ("abc", "a"),
    ("[a-c_]x", "abc_"),
    ("-?[0-9]+", "-0123456789"),
    ("(?:x|y?)z", "xyz"),
    ("(?!foo)[fg]", "fg"),
    ("a*b+", "ab"),
])
def test_first_characters_of_patterns(pattern, expected):
    assert tables.first_chars(pattern) == set(expected)


def test_first_characters_are_all_where_unsure():
    everything = {chr(i) for i in range(0x80)} | {lalr.OTHER}
    for pattern in (r"\s+", r"[^\n]x", r".", "(?i:abc)", "é"):
        got = tables.first_chars(pattern)
        assert got == everything or (pattern == "é" and got == {lalr.OTHER}), pattern


def test_stale_lean_tables_fall_back_to_larks_parser(monkeypatch):
    text = "robot r { dof A absolute }\naction A { (A, 0, 1, t) }\n"
    lean_module = parser.parse(text, "r.act")
    lalr.lean.cache_clear()
    monkeypatch.setattr(act_lean, "GRAMMAR", "an older grammar")
    try:
        assert lalr.lean() is None
        module, diags = parser.parse(text, "r.act")
        assert diags == [] and module.body[0].name.text == "r"
        assert (module, diags) == lean_module
    finally:
        lalr.lean.cache_clear()


def test_regenerating_the_lean_tables_gives_the_committed_file():
    committed = tables.generated_path("act_lean.py").read_text(encoding="utf-8")
    assert tables.render_lean() == committed, "grammar/act_lean.py is stale: run `python -m animotion.grammar.tables`"


def test_the_committed_compiled_unions_are_this_interpreters_and_complete():
    """act_sre.py holds every union the scanner may compile, coded as this interpreter's `re`
    codes it (on another interpreter it is not used: see the next test)."""
    from animotion.grammar import act_sre

    if act_sre.KEY != lalr.sre_key():
        pytest.skip(f"act_sre.py is for {act_sre.KEY}, this interpreter is {lalr.sre_key()}")
    committed = tables.generated_path("act_sre.py").read_text(encoding="utf-8")
    assert lalr.render_compiled() == committed, "grammar/act_sre.py is stale: run `python -m animotion.grammar.tables`"
    assert sorted(act_sre.PATTERNS) == sorted(lalr.lean().patterns())
    for pattern in act_sre.PATTERNS:
        ours, theirs = lalr.compiled(pattern), re.compile(pattern)
        assert type(ours) is type(theirs)
        assert (ours.pattern, ours.flags, ours.groups, ours.groupindex) == (theirs.pattern, theirs.flags, theirs.groups, theirs.groupindex)


def test_compiled_unions_of_another_interpreter_are_compiled_here(monkeypatch):
    from animotion.grammar import act_sre

    pattern = next(iter(act_sre.PATTERNS))
    lalr._ready.cache_clear()
    monkeypatch.setattr(act_sre, "KEY", ("another", (9, 9), 0, 0, 0))
    monkeypatch.setattr(act_sre, "PATTERNS", {pattern: (0, (), 0, {}, ())})  # code no interpreter accepts
    try:
        assert lalr.compiled(pattern).groupindex == re.compile(pattern).groupindex
    finally:
        lalr._ready.cache_clear()


def test_the_lean_parse_with_compiled_unions_is_the_parse_with_re_compile(monkeypatch):
    """The same AST from unions made by `re.compile` (as on another interpreter)."""
    text = (ROOT / "library" / "pet.act").read_text(encoding="utf-8")
    with building("pet.act") as conv:
        ready = repr(conv.root(lalr.LeanParser(act_lean).parse(normalize_newlines(text), conv)))
    monkeypatch.setattr(lalr, "compiled", re.compile)
    with building("pet.act") as conv:
        plain = repr(conv.root(lalr.LeanParser(act_lean).parse(normalize_newlines(text), conv)))
    assert ready == plain
