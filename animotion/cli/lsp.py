"""`animotion lsp`: the language server, over stdio (for editors; see docs/editor.md)."""
from __future__ import annotations

import importlib.util

import click

from animotion.diagnostics import AnimotionError


@click.command("lsp")
@click.option("--stdio", is_flag=True, help="Talk over stdin/stdout (the default and only transport; accepted for editors that pass it).")
def command(stdio: bool) -> None:
    """Run the .act language server: live diagnostics, hover, go to definition, references, completion, outline."""
    if importlib.util.find_spec("pygls") is None or importlib.util.find_spec("lsprotocol") is None:
        raise AnimotionError("the language server needs pygls: pip install 'animotion[lsp]'")
    from animotion.lsp.server import main

    main()


__all__ = ["command"]
