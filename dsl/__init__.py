"""Parsing: .act text → AST with source spans, and syntax diagnostics.

    module, diagnostics = parse(text, path)
"""
from .parser import grammar, parse
from .source import decode

__all__ = ["parse", "decode", "grammar"]
