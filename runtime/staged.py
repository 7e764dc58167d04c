"""Work done in stages: an evaluation that a real-time step spreads over several frames.

An evaluation of a block of motion costs ~0.3-0.7 ms of Python and numpy calls, almost
all of it fixed per call (the frames it covers add ~1 µs each), so it cannot be made
cheaper by asking for fewer frames — only spread.  Its code is written once, as a
generator that pauses (a bare `yield`) between stages of ~0.1 ms and returns its result;
`drain` runs one to the end (the batch and every caller that wants the value now), and
`Staged` runs one a stage at a time.  The stages are the same computations in the same
order either way: the results are identical.
"""
from __future__ import annotations

from typing import Generator, Generic, TypeVar

import numpy as np

T = TypeVar("T")


def drain(gen: Generator[None, None, T]) -> T:
    """Run a staged computation to the end: its result (with numpy's floating-point
    warnings off, as `Staged` runs each stage)."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        while True:
            try:
                next(gen)
            except StopIteration as stop:
                return stop.value


class Staged(Generic[T]):
    """A staged computation in progress: `advance()` one stage at a time, `result()` the
    rest and the value.  Each stage runs with numpy's floating-point warnings off, as the
    compositor's evaluations do (an overflow is caught and reported there, per frame)."""

    __slots__ = ("_gen", "_done", "_value", "stages")

    def __init__(self, gen: Generator[None, None, T]) -> None:
        self._gen, self._done, self._value = gen, False, None
        self.stages = 0  # stages run so far

    @property
    def done(self) -> bool:
        return self._done

    def advance(self) -> bool:
        """Run the next stage; True when the computation has finished."""
        if not self._done:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                try:
                    next(self._gen)
                    self.stages += 1
                except StopIteration as stop:
                    self._done, self._value = True, stop.value
        return self._done

    def result(self) -> T:
        """The value (running what is left first)."""
        while not self.advance():
            pass
        return self._value
