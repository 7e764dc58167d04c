"""What a process does before it steps frames in real time."""
from __future__ import annotations

import gc


def freeze_heap() -> None:
    """Collect now, then keep every object alive at this moment out of the cyclic garbage
    collector's reach (`gc.freeze`).  A live session holds its program, compiler and
    parser objects (~40 k for pet.act); a full collection walked them all, a 70 ms pause
    in one step — seventy frames at 1 kHz.  After this, collections walk only what the
    session makes.  Call it once, after `Runtime.prime()`, in a process that runs a live
    loop (not in a library or a test: frozen objects' cycles are never collected)."""
    gc.collect()
    gc.freeze()
