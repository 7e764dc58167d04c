"""Loading a program and everything it imports.

Imports resolve relative to the importing file, then in the library. Files are
keyed by their real path, so importing one file twice (directly or through a
diamond) loads it once; meeting a file that is still being loaded is a cycle,
reported at the import that closes it.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

from animotion.diagnostics import Diagnostic, DiagnosticBag, Span
from animotion.dsl import ast, decode, parse
from animotion.records import Record


def default_library_dir() -> Path:
    from animotion.library import folder

    return folder()


class Loaded(Record):
    _fields = ("modules", "sources", "diagnostics")
    modules: list[ast.Module]  # imports before importers
    sources: dict[str, str]
    diagnostics: DiagnosticBag

    def __init__(
        self,
        modules: list[ast.Module] | None = None,
        sources: dict[str, str] | None = None,
        diagnostics: DiagnosticBag | None = None,
    ):
        # a field not given starts empty, a fresh one each (the dataclass's default factories)
        self.modules = [] if modules is None else modules
        self.sources = {} if sources is None else sources
        self.diagnostics = DiagnosticBag() if diagnostics is None else diagnostics


def read_text(path: str, span: Span, code: str, what: str) -> tuple[str | None, list[Diagnostic]]:
    """The decoded text of `path`, or None and one diagnostic at `span`."""
    bag = DiagnosticBag()
    if os.path.isdir(path):
        bag.error(code, f"{what} `{path}` is a directory, not an .act file", span)
        return None, bag.items
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        bag.error(code, f"cannot read {what} `{path}`: {e.strerror or e}", span)
        return None, bag.items
    return decode(data, path)


def resolve_import(target: str, importer: str, library_dir: str | Path | None = None) -> str | None:
    """The file `import "target"` in `importer` loads: next to the importer, then in the library."""
    library = Path(library_dir) if library_dir is not None else default_library_dir()
    base = os.path.dirname(importer) if not importer.startswith("<") else "."
    for candidate in (os.path.join(base, target), str(library / target)):
        if os.path.isfile(candidate):
            return os.path.normpath(candidate)
    return None


class Loader:
    def __init__(self, library_dir: str | Path | None, parser: Callable | None = None):
        self.library_dir = Path(library_dir) if library_dir is not None else default_library_dir()
        self.parse = parser or parse  # the editor passes a caching parser (dsl.parser.StatementCache)
        self.out = Loaded()
        self._done: set[str] = set()
        self._stack: list[tuple[str, str]] = []  # (real path, display path) being loaded

    def load_text(self, text: str, path: str) -> None:
        self._visit(path, text)

    def load_file(self, path: str) -> None:
        text, diags = read_text(path, Span.point(path), "E200", "file")
        if diags and not os.path.exists(path):
            diags = [self._with_library_hint(d, path) for d in diags]
        for d in diags:
            self.out.diagnostics.add(d)
        if text is not None:
            self._visit(path, text)

    def _with_library_hint(self, d, path: str):
        """A missing bare name may be a slip for a library file: say which."""

        from animotion.diagnostics import suggest

        names = sorted(p.name for p in self.library_dir.glob("*.act")) if self.library_dir.is_dir() else []
        close = suggest(os.path.basename(path), names)
        if close:
            return d.replace(message=f"{d.message}; did you mean the library's `{close}`?")
        if names and os.path.basename(path) == path:
            return d.replace(message=f"{d.message} (the library has: {', '.join(names)})")
        return d

    def _resolve(self, target: str, importer: str) -> str | None:
        return resolve_import(target, importer, self.library_dir)

    def _visit(self, path: str, text: str) -> None:
        real = os.path.realpath(path) if not path.startswith("<") else path
        self._done.add(real)
        self._stack.append((real, path))
        self.out.sources[path] = text
        module, diags = self.parse(text, path)
        for d in diags:
            self.out.diagnostics.add(d)
        for decl in module.body:
            if isinstance(decl, ast.Import):
                self._import(decl, path)
        self._stack.pop()
        self.out.modules.append(module)

    def _import(self, imp: ast.Import, importer: str) -> None:
        bag = self.out.diagnostics
        found = self._resolve(imp.target, importer)
        if found is None:
            bag.error("E201", f"cannot find `{imp.target}` (looked next to this file and in the library)", imp.span)
            return
        real = os.path.realpath(found)
        on_stack = [display for r, display in self._stack]
        if any(r == real for r, _ in self._stack):
            start = next(i for i, (r, _) in enumerate(self._stack) if r == real)
            chain = " → ".join(os.path.basename(p) for p in on_stack[start:] + [found])
            bag.error("E203", f"import cycle: {chain}", imp.span)
            return
        if real in self._done:
            return  # importing one file twice is harmless
        text, diags = read_text(found, imp.span, "E202", "import")
        for d in diags:
            bag.add(d)
        if text is not None:
            self._visit(found, text)


def load(path: str, text: str | None = None, library_dir: str | Path | None = None, parser: Callable | None = None) -> Loaded:
    """Parse `path` (or `text` standing for it) and every file it imports."""
    loader = Loader(library_dir, parser)
    if text is None:
        loader.load_file(path)
    else:
        loader.load_text(text, path)
    return loader.out
