"""Checking a command's output before any work is done, so nothing the user wrote is lost.

- An output may not land on a source: the program, any file it imports, or any
  `.act` file (`compile pet.act -o pet.act` is a slip, not a wish).
- It must be writable where it is (`animotion.files.check_output`: a regular
  file or nothing, in a folder that exists and takes files), checked before
  rendering rather than after.
- The writers themselves write through `animotion.files` (atomic, mode-keeping).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

from animotion.diagnostics import OutputError


def guard_output(output: str, sources: Iterable[str] = ()) -> None:
    """OutputError (exit 2) when `output` would overwrite a source file or cannot be written."""
    from animotion.files import check_output

    if output == "-":
        return
    out = Path(output)
    if out.suffix.lower() == ".act":
        raise OutputError(f"-o {output}: refusing to write over an .act file (outputs are .plan, .csv, .npz or pictures)")
    target = out.resolve()
    for src in sources:
        if not src.startswith("<") and Path(src).resolve() == target:
            raise OutputError(f"-o {output}: that is one of the program's own source files")
    check_output(out)
