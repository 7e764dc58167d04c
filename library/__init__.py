"""The standard library of `.act` files (the paper's pet robot and friends).

`resolve(name)` finds a bare library name such as ``pet.act``.
"""
from __future__ import annotations

from pathlib import Path


def folder() -> Path:
    """The library's folder: its files are package data beside this module (the package is a
    folder, installed or editable; importlib.resources would cost a lint ~5 ms of imports)."""
    return Path(__file__).parent


def path_of(name: str) -> Path | None:
    """The on-disk path of library file `name`, or None when there is none."""
    candidate = folder() / name
    if candidate.is_file():
        return candidate
    return None


def names() -> list[str]:
    """Every `.act` file the library ships, sorted."""
    return sorted(p.name for p in folder().iterdir() if p.name.endswith(".act"))
