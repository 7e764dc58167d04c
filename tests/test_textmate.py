"""The editor grammar (editors/vscode/syntaxes/act.tmLanguage.json) against the parser itself.

The library is tokenized by the real VS Code engine (vscode-textmate + vscode-oniguruma, in
node; `.ci/run` installs them into tests/textmate/) and every token the Lark lexer reads —
keywords, names, numbers with units, inputs, brackets — and every comment must get the colour
class it should. The grammar is generated from the Lark grammar's keywords; a test checks the
committed file is what the generator writes, so the two cannot drift.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

from animotion.dsl import grammar
from animotion.dsl.formatter import find_comments
from animotion.dsl.keywords import keywords, reserved
from animotion.library import path_of
from animotion.runtime.ops import CALLABLE, PERIODIC

ROOT = Path(__file__).resolve().parents[1]
GRAMMAR = ROOT / "editors" / "vscode" / "syntaxes" / "act.tmLanguage.json"
NODE_DIR = ROOT / "tests" / "textmate"
LIBRARY = [Path(path_of("pet.act")), Path(path_of("lamp.act"))]


def test_grammar_file_is_generated_from_the_lark_grammar():
    p = subprocess.run([sys.executable, str(ROOT / "editors" / "vscode" / "build_grammar.py"), "--check"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr


def test_keywords_read_from_the_grammar_are_its_reserved_words():
    # the literals the parser spells out are exactly the words a NAME may not be
    assert set(keywords()) == set(reserved())
    assert {"action", "behaviour", "behavior", "absolute", "unfiltered", "trigger", "none", "t"} <= set(keywords())
    text = GRAMMAR.read_text(encoding="utf-8")
    for word in keywords():
        assert word in text, word


def test_vscode_extension_folder_is_complete():
    ext = ROOT / "editors" / "vscode"
    pkg = json.loads((ext / "package.json").read_text(encoding="utf-8"))
    (lang,) = pkg["contributes"]["languages"]
    assert lang["extensions"] == [".act"]
    (g,) = pkg["contributes"]["grammars"]
    assert (ext / g["path"]).resolve() == GRAMMAR and g["scopeName"] == "source.act"
    config = json.loads((ext / lang["configuration"]).read_text(encoding="utf-8"))
    assert config["comments"]["lineComment"] == "#"
    assert ["(", ")"] in config["brackets"] and ["[", "]"] in config["brackets"] and ["{", "}"] in config["brackets"]
    main = (ext / pkg["main"]).read_text(encoding="utf-8")
    assert "vscode-languageclient" in main and '"lsp"' in main  # the client starts `animotion lsp`
    assert json.loads((ext / "package-lock.json").read_text(encoding="utf-8"))["packages"]["node_modules/vscode-languageclient"]
    if shutil.which("node"):
        p = subprocess.run([shutil.which("node"), "--check", str(ext / pkg["main"])], capture_output=True, text=True, timeout=60)
        assert p.returncode == 0, p.stderr


@cache
def _tokenized() -> dict[str, list]:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the TextMate engine test needs it (CI installs nodejs)")
    if not (NODE_DIR / "node_modules" / "vscode-textmate").is_dir() or not (NODE_DIR / "node_modules" / "vscode-oniguruma").is_dir():
        pytest.skip("vscode-textmate / vscode-oniguruma are not installed: run `npm ci` in tests/textmate")
    p = subprocess.run([node, str(NODE_DIR / "tokenize.mjs"), str(GRAMMAR), *map(str, LIBRARY)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def scope_at(tokens, line: int, col0: int) -> list[str]:
    for ln, start, end, scopes in tokens:
        if ln == line and start <= col0 < end:
            return scopes
    return []


LITERAL_KEYWORDS = {"DOF_KIND", "FILTERED", "BEHAVIOUR"}


def expected_scope(tok) -> str | None:
    kind = tok.type
    if kind == "TIME":
        return "variable.language.time.act"
    if kind == "NONE":
        return "constant.language.none.act"
    if kind in LITERAL_KEYWORDS or (str(tok.value).isalpha() and str(tok.value) in keywords()):
        return "keyword."
    if kind in ("NUMBER", "SIGNED", "DURATION", "RATE"):
        return "constant.numeric.act"
    if kind == "INPUT":
        return "variable.other.input.act"
    if kind == "STRING":
        return "string.quoted.double.act"
    if kind in ("LPAR", "RPAR"):
        return "punctuation.section.tuple."
    if kind in ("LSQB", "RSQB"):
        return "punctuation.section.weighted."
    if kind in ("LBRACE", "RBRACE"):
        return "punctuation.section.block."
    return None


@pytest.mark.parametrize("path", LIBRARY, ids=lambda p: p.name)
def test_the_real_textmate_engine_colours_the_library_as_the_parser_reads_it(path):
    tokens = _tokenized()[str(path)]
    text = path.read_text(encoding="utf-8")
    builtins = set(CALLABLE) | set(PERIODIC)
    checked = 0
    for tok in grammar().parse_interactive(text).iter_parse():
        if tok.type == "$END":
            continue
        scopes = scope_at(tokens, tok.line, tok.column - 1)
        where = f"{path.name}:{tok.line}:{tok.column} {tok.type} {tok.value!r}: {scopes}"
        want = expected_scope(tok)
        if want is not None:
            assert any(s.startswith(want) for s in scopes), where
        elif tok.type == "NAME":
            if tok.value in builtins:
                assert "support.function.builtin.act" in scopes, where
            else:  # a user's name is never coloured as a keyword, number or comment
                assert not any(s.startswith(("keyword", "constant", "comment")) for s in scopes), where
        if tok.type in ("DURATION", "RATE"):  # the unit too
            unit_col = tok.column - 1 + len(str(tok.value).rstrip()) - 1
            assert "keyword.other.unit.act" in scope_at(tokens, tok.line, unit_col), where
        checked += 1
    for c in find_comments(text):
        for col in (c.col - 1, c.col - 1 + len(c.text) - 1):
            assert "comment.line.number-sign.act" in scope_at(tokens, c.line, col), f"{path.name}:{c.line}: comment"
    assert checked > 500  # every token of the file was looked at


def test_declared_names_are_coloured_as_definitions():
    tokens = _tokenized()[str(LIBRARY[0])]
    lines = LIBRARY[0].read_text(encoding="utf-8").split("\n")
    for needle in ("action PIGEON WALK tempo", "function BREATH =", "behaviour HAPPY group", "noise NOISE1"):
        i = next(k for k, line in enumerate(lines) if line.startswith(needle))
        col = len(needle.split()[0]) + 1
        assert "entity.name.function.act" in scope_at(tokens, i + 1, col), needle
    # and a multi-word name stops before the keyword that follows it
    i = next(k for k, line in enumerate(lines) if line.startswith("action PIGEON WALK tempo"))
    assert any(s.startswith("keyword") for s in scope_at(tokens, i + 1, len("action PIGEON WALK ")))
