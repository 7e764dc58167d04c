"""Root-first lexing (dsl/lexer.py) gives the stock contextual lexer's tokens and errors.

Each text is parsed by two parsers loaded from the committed tables: the one
`dsl.parser.grammar()` returns (root-first) and a stock one. Both token streams
are recorded as the parser pulls them, with every position field, and the
outcome compared: the AST, or the error's class, message, position, token and
expected set."""
from __future__ import annotations

import importlib.util
import random
from pathlib import Path

import pytest

from animotion.dsl.lexer import install
from animotion.dsl.parser import grammar
from animotion.dsl.recovery import split_statements
from animotion.dsl.transform import Built, TooDeep, building
from animotion.grammar import act_tables
from animotion.grammar.lark_standalone import Lark, UnexpectedInput

ROOT = Path(__file__).resolve().parent.parent
FILES = sorted([*ROOT.glob("library/*.act"), *ROOT.glob("tests/golden/**/*.act")])
# pieces of the language and a few that are not (from test_fuzz_frontend's token soup)
PIECES = ["(", ")", "{", "}", "[", "]", ",", "-", "+", "*", "/", "->", "=", '"', "#", "\n", " ", "0", "-1", "1e9",
          "0.5 s", "3 ms", "2 /s", "-2/s", "t", "gaze.x", "rsin", "NOISE1", "action", "behaviour", "behavior", "rest",
          "trigger(", "follow(", "at", "import \"x.act\"", "\x00", "é", "\t", "@", "$", ".5", "5.", "x1", "_", "none",
          "robot r {", "dof", "absolute", "relative", "filtered", "range", "idle", "rate", "gap 2 s", "keys", ":"]


@pytest.fixture(scope="module")
def stock() -> Lark:
    return Lark._load_from_dict(act_tables.DATA, act_tables.MEMO, tree_class=Built)


def _recorded(parser: Lark, text: str) -> tuple[list[tuple], tuple]:
    """(tokens the parser read, outcome) of parsing `text`."""
    tokens: list[tuple] = []
    contextual = parser.parser.lexer
    lex = type(contextual).lex

    def recording(lexer_state, parser_state):
        for t in lex(contextual, lexer_state, parser_state):
            tokens.append((t.type, str(t), t.start_pos, t.line, t.column, t.end_line, t.end_column, t.end_pos))
            yield t

    contextual.lex = recording
    try:
        with building("t.act", 0) as conv:
            outcome: tuple = ("ok", conv.root(parser.parse(text)))
    except UnexpectedInput as e:
        token = getattr(e, "token", None)
        outcome = (type(e).__name__, str(e), e.pos_in_stream, e.line, e.column, getattr(e, "char", None),
                   token and (token.type, str(token)), sorted(getattr(e, "expected", None) or ()),
                   sorted(getattr(e, "allowed", None) or ()), getattr(e.state, "position", None))
    except TooDeep:
        outcome = ("too deep",)
    finally:
        del contextual.lex
    return tokens, outcome


def _same(stock: Lark, text: str) -> tuple:
    got = _recorded(grammar(), text)
    assert got == _recorded(stock, text), repr(text[:200])
    return got


def test_root_first_is_installed():
    # the committed grammar has no keyword embedded in a regex terminal (NAME excludes them itself)
    assert install(Lark._load_from_dict(act_tables.DATA, act_tables.MEMO, tree_class=Built))
    assert grammar().parser.lexer.root_lexer.callback == {}


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_files_lex_the_same(stock, path):
    tokens, outcome = _same(stock, path.read_text(encoding="utf-8"))
    assert len(tokens) > 20 and outcome[0] == "ok"


def test_generated_program_lexes_the_same(stock, monkeypatch):
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))  # compile.py imports its sibling processes.py
    spec = importlib.util.spec_from_file_location("bench_compile", ROOT / "benchmarks" / "compile.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    text = bench.generate()
    _same(stock, text[: len(text) // 10].rsplit("\naction", 1)[0] + "\n")


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_mutated_files_fail_the_same(stock, path):
    """A piece inserted, a character deleted, or the text cut short, in statements spread over the file
    (two statements at a time: the parse of a whole file up to an error is slow, not more telling)."""
    chunks = [c.text for c in split_statements(path.read_text(encoding="utf-8"))]
    rnd = random.Random(path.name)
    for _ in range(40):
        i = rnd.randrange(len(chunks))
        text = "".join(chunks[i:i + 2])
        at = rnd.randrange(len(text) + 1)
        _same(stock, text[:at] + rnd.choice(PIECES) + text[at:])
        _same(stock, text[:at] + text[at + 1:])
        _same(stock, text[:at])


def test_token_soup_fails_the_same(stock):
    rnd = random.Random(7)
    kinds = set()
    for _ in range(400):
        text = "".join(rnd.choice(PIECES) + rnd.choice(["", " ", "\n"]) for _ in range(rnd.randrange(1, 25)))
        kinds.add(_same(stock, text)[1][0])
    assert {"UnexpectedCharacters", "UnexpectedToken", "ok"} <= kinds
