"""`animotion lsp` in a real LSP session over stdio: pygls's own client starts the real command
as a subprocess and speaks JSON-RPC to it — initialize, open a broken file, get lint's
diagnostics, fix it, get an empty list; hover, definition, references, completion and the
outline on the pet library."""
from __future__ import annotations

import asyncio
import os
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the language server is the optional extra: pip install -e '.[lsp]'")
pytest.importorskip("lsprotocol", reason="the language server is the optional extra: pip install -e '.[lsp]'")

from lsprotocol import types as lsp  # noqa: E402
from pygls.lsp.client import LanguageClient  # noqa: E402
from pygls.uris import from_fs_path  # noqa: E402

from animotion.library import path_of  # noqa: E402

TIMEOUT = 60  # seconds for any one answer; the session ends by itself


class Session:
    """A client with the server's published diagnostics collected per URI."""

    def __init__(self) -> None:
        self.client = LanguageClient("animotion-test", "1")
        self.published: asyncio.Queue = asyncio.Queue()

        @self.client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def on_diagnostics(params: lsp.PublishDiagnosticsParams) -> None:  # pygls passes the client only to a first parameter named `ls`
            self.published.put_nowait(params)

    async def start(self) -> lsp.InitializeResult:
        await self.client.start_io(sys.executable, "-m", "animotion", "lsp")
        return await asyncio.wait_for(self.client.initialize_async(lsp.InitializeParams(
            process_id=os.getpid(), root_uri=None, capabilities=lsp.ClientCapabilities())), TIMEOUT)

    async def diagnostics_for(self, uri: str) -> list[lsp.Diagnostic]:
        while True:
            got = await asyncio.wait_for(self.published.get(), TIMEOUT)
            if got.uri == uri:
                return list(got.diagnostics)

    def open(self, uri: str, text: str) -> None:
        self.client.text_document_did_open(lsp.DidOpenTextDocumentParams(
            text_document=lsp.TextDocumentItem(uri=uri, language_id="act", version=1, text=text)))

    async def stop(self) -> None:
        await asyncio.wait_for(self.client.shutdown_async(None), TIMEOUT)
        self.client.exit(None)
        await asyncio.wait_for(self.client.stop(), TIMEOUT)


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 4 * TIMEOUT))


BROKEN = """robot r {
    dof ARM absolute range 0.1 0.9
}
action WAVE {
    (ARM, 0.1 0.9, rsin)
}
behaviour B { [WAVE, 1.0] }
"""


def test_broken_file_gets_lints_diagnostics_then_an_empty_list_once_fixed(tmp_path):
    path = tmp_path / "wave.act"
    path.write_text(BROKEN, encoding="utf-8")
    uri = from_fs_path(str(path))

    async def session():
        s = Session()
        init = await s.start()
        caps = init.capabilities
        assert caps.hover_provider and caps.definition_provider and caps.references_provider
        assert caps.document_symbol_provider and caps.completion_provider
        s.open(uri, BROKEN)
        first = await s.diagnostics_for(uri)
        # the same code, place and words as `animotion lint` (wave.act:5:15: error[E102]: ...)
        assert [(d.code, d.range.start.line, d.range.start.character) for d in first] == [("E102", 4, 14)]
        assert first[0].severity == lsp.DiagnosticSeverity.Error and "expected" in first[0].message
        # an edit that fixes the comma but maps `sin`: now a W411 warning (lint sees the motion)
        s.client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            text_document=lsp.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[lsp.TextDocumentContentChangePartial(
                range=lsp.Range(start=lsp.Position(line=4, character=13), end=lsp.Position(line=4, character=23)),
                text=", 0.9, sin")]))  # `    (ARM, 0.1 0.9, rsin)` -> `    (ARM, 0.1, 0.9, sin)`
        second = await s.diagnostics_for(uri)
        assert [d.code for d in second] == ["W411"], [d.message for d in second]
        assert second[0].severity == lsp.DiagnosticSeverity.Warning and "0.8 below" in second[0].message
        # the whole text replaced by the good program: an empty list
        fixed = BROKEN.replace("(ARM, 0.1 0.9, rsin)", "(ARM, 0.1, 0.9, rsin)")
        s.client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            text_document=lsp.VersionedTextDocumentIdentifier(uri=uri, version=3),
            content_changes=[lsp.TextDocumentContentChangeWholeDocument(text=fixed)]))
        assert await s.diagnostics_for(uri) == []
        await s.stop()

    run(session())


def test_diagnostics_are_lints_with_their_related_notes(tmp_path):
    from animotion.compiler import compile_file

    path = tmp_path / "twice.act"
    text = ("robot r {\n    dof ARM absolute\n}\n"
            "action A {\n    (ARM, 0.1, 0.9, rsin)\n    (ARM, 0.2, 0.8, rcos)\n}\nbehaviour B { [A, 1.0], [MISSING, 1.0] }\n")
    path.write_text(text, encoding="utf-8")
    uri = from_fs_path(str(path))
    lint = [d for d in compile_file(str(path)).diagnostics if d.span.path == str(path)]
    assert {d.code for d in lint} == {"E218", "E206"} and any(d.related for d in lint)

    async def session():
        s = Session()
        await s.start()
        s.open(uri, text)
        got = await s.diagnostics_for(uri)
        await s.stop()
        return got

    got = run(session())
    assert len(got) == len(lint)
    for d, g in zip(lint, got):
        assert (g.code, g.message) == (d.code, d.message)
        assert (g.range.start.line + 1, g.range.start.character + 1, g.range.end.line + 1, g.range.end.character + 1) == \
            (d.span.line, d.span.col, d.span.end_line, d.span.end_col)
        related = [(r.message, r.location.range.start.line + 1, r.location.range.start.character + 1, r.location.uri)
                   for r in g.related_information or ()]
        assert related == [(r.message, r.span.line, r.span.col, uri) for r in d.related]


def _pos(text: str, needle: str, nth: int = 0, offset: int = 0) -> lsp.Position:
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    line = text.count("\n", 0, at)
    return lsp.Position(line=line, character=at - (text.rfind("\n", 0, at) + 1) + offset)


def test_hover_definition_references_completion_and_outline_on_the_pet(tmp_path):
    # a user's file importing the library: definitions resolve across the import
    lib = Path(path_of("pet.act"))
    pet_text = lib.read_text(encoding="utf-8")
    mine = tmp_path / "mine.act"
    mine_text = 'import "pet.act"\n\naction WIGGLE { (NECK, 0.55, 0.65, BREATH(t + 0.2)) }\nbehaviour JOLLY { [WIGGLE, 1.0], [HAPPY FACE, 0.5] }\n'
    mine.write_text(mine_text, encoding="utf-8")
    pet_uri, mine_uri = from_fs_path(str(lib)), from_fs_path(str(mine))

    async def session():
        s = Session()
        await s.start()
        s.open(pet_uri, pet_text)
        assert await s.diagnostics_for(pet_uri) == []  # the library lints clean
        doc = lsp.TextDocumentIdentifier(uri=pet_uri)

        async def hover(needle, skip=1):  # the cursor `skip` characters into the needle
            h = await asyncio.wait_for(s.client.text_document_hover_async(
                lsp.HoverParams(text_document=doc, position=_pos(pet_text, needle, 0, skip))), TIMEOUT)
            return h.contents.value

        dof = await hover("NECK       absolute")
        assert "**dof** `NECK`" in dof and "rest 0.6" in dof and "range [0, 1]" in dof
        action = await hover("action PIGEON WALK", 9)
        assert "tempo 2" in action and "(NECK, 0.5, 0.7, rsin)" in action and "→ 0.5 .. 0.7" in action
        func = await hover("function BREATH", 10)
        assert "function BREATH = 0.8 * rsin(t / 3) + 0.2 * NOISE1" in func and "measured range" in func
        beh = await hover("behaviour HAPPY", 11)
        assert "group `face`" in beh and "rise 0.6 s" in beh and "[HAPPY FACE, 1]" in beh
        noise = await hover("noise NOISE1", 7)
        assert "seed 1" in noise and "measured range" in noise

        # definition of a use: BREATHE's BREATH goes to `function BREATH`
        use = _pos(pet_text, "(BACK, 0.14, 0.3, BREATH)", 0, len("(BACK, 0.14, 0.3, "))
        loc = await asyncio.wait_for(s.client.text_document_definition_async(
            lsp.DefinitionParams(text_document=doc, position=use)), TIMEOUT)
        assert loc.uri == pet_uri and loc.range.start == _pos(pet_text, "BREATH =")

        refs = await asyncio.wait_for(s.client.text_document_references_async(lsp.ReferenceParams(
            text_document=doc, position=_pos(pet_text, "NOISE4 seed"),
            context=lsp.ReferenceContext(include_declaration=True))), TIMEOUT)
        assert len(refs) == pet_text.count("NOISE4")  # every use, and the definition

        symbols = await asyncio.wait_for(s.client.text_document_document_symbol_async(
            lsp.DocumentSymbolParams(text_document=doc)), TIMEOUT)
        names = [x.name for x in symbols]
        assert names[0] == "pet" and [c.name for c in symbols[0].children][:2] == ["EYEBROW", "EYELID"]
        assert "PIGEON WALK" in names and "HAPPY" in names and "demo" in names

        # across an import: the user's file
        s.open(mine_uri, mine_text)
        assert await s.diagnostics_for(mine_uri) == []
        mdoc = lsp.TextDocumentIdentifier(uri=mine_uri)
        loc = await asyncio.wait_for(s.client.text_document_definition_async(
            lsp.DefinitionParams(text_document=mdoc, position=_pos(mine_text, "HAPPY FACE", 0, 2))), TIMEOUT)
        assert Path(loc.uri.removeprefix("file://")).resolve() == lib.resolve()
        assert loc.range.start == _pos(pet_text, "HAPPY FACE {")

        # completion: DOFs first in a tuple, functions after a comma
        async def complete_at_end(text: str, version: int) -> set[str]:
            s.client.text_document_did_change(lsp.DidChangeTextDocumentParams(
                text_document=lsp.VersionedTextDocumentIdentifier(uri=mine_uri, version=version),
                content_changes=[lsp.TextDocumentContentChangeWholeDocument(text=text)]))
            end = lsp.Position(line=text.count("\n"), character=len(text.rsplit("\n", 1)[-1]))
            got = await asyncio.wait_for(s.client.text_document_completion_async(lsp.CompletionParams(
                text_document=mdoc, position=end)), TIMEOUT)
            return {i.label for i in got.items}

        labels = await complete_at_end(mine_text + "action MORE { (", 2)
        assert "NECK" in labels and "BREATH" not in labels
        labels = await complete_at_end(mine_text + "action MORE { (NECK, 0.5, 0.6, ", 3)
        assert {"BREATH", "NOISE1", "rsin", "gaze.x", "t"} <= labels and "NECK" not in labels
        await s.stop()

    run(session())


def test_without_pygls_the_command_says_what_to_install(tmp_path):
    # a Python that cannot import pygls: the real command, a clear message, exit 1
    blocker = tmp_path / "block"
    blocker.mkdir()
    (blocker / "pygls.py").write_text("raise ImportError('blocked for the test')\n", encoding="utf-8")
    (blocker / "sitecustomize.py").write_text(
        "import importlib.util, sys\n"
        "_find = importlib.util.find_spec\n"
        "importlib.util.find_spec = lambda name, *a: None if name.split('.')[0] == 'pygls' else _find(name, *a)\n",
        encoding="utf-8")
    import subprocess

    env = dict(os.environ, PYTHONPATH=str(blocker))
    p = subprocess.run([sys.executable, "-m", "animotion", "lsp"], capture_output=True, text=True, env=env, timeout=60, stdin=subprocess.DEVNULL)
    assert p.returncode == 1 and "pip install 'animotion[lsp]'" in p.stderr and "Traceback" not in p.stderr
