"""Frozen value records without the dataclass decorator's cost.

`@dataclass` generates and execs the source of `__init__`, `__eq__`, `__repr__`
(and `__setattr__`/`__hash__` when frozen) for every class, at every start: ~1 ms
a class, and a lint defines dozens. `Frozen` gives what a frozen, slotted
dataclass gives once for all its subclasses; each subclass lists its fields in
`__slots__` and sets them in its own `__init__` with `_set`, and `replace` makes
a changed copy. Classes used with `dataclasses.fields` stay dataclasses.
"""
from __future__ import annotations

_set = object.__setattr__  # how a frozen record sets its fields, once, in __init__


class _ByValue:
    """What both kinds share: the fields' names (`_names`, each subclass's own), equality
    by value, a dataclass-style repr, pattern matching."""

    __slots__ = ()
    _names: tuple[str, ...] = ()

    def __init_subclass__(cls) -> None:
        cls._names = cls._field_names()
        cls.__match_args__ = cls._names

    @classmethod
    def _field_names(cls) -> tuple[str, ...]:
        raise NotImplementedError

    def _values(self) -> tuple:
        return tuple(getattr(self, f) for f in self._names)

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._values() == other._values()  # type: ignore[attr-defined]

    def __repr__(self) -> str:
        return f"{type(self).__qualname__}({', '.join(f'{f}={getattr(self, f)!r}' for f in self._names)})"


class Frozen(_ByValue):
    """Fields in `__slots__`, equality and hash by value, a dataclass-style repr, pattern
    matching, pickling, and no assignment after __init__."""

    __slots__ = ()

    @classmethod
    def _field_names(cls) -> tuple[str, ...]:
        return cls.__slots__

    def __hash__(self) -> int:
        return hash(self._values())

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError(f"cannot assign to field {name!r} of a frozen {type(self).__name__}")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"cannot delete field {name!r} of a frozen {type(self).__name__}")

    def __reduce__(self):
        return type(self), self._values()

    def replace(self, **changes: object):
        """A copy with some fields changed (as `dataclasses.replace` gives a dataclass's)."""
        unknown = set(changes) - set(self._names)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field {sorted(unknown)[0]!r}")
        return type(self)(**{f: changes.get(f, getattr(self, f)) for f in self._names})


class Record(_ByValue):
    """What a plain (mutable) dataclass gives: fields named in `_fields`, set by the subclass's
    own `__init__`; equality by value (so, like a dataclass's, no hash), a dataclass-style repr,
    pattern matching. Instances keep a `__dict__`, as a dataclass's do."""

    _fields: tuple[str, ...] = ()
    __hash__ = None  # type: ignore[assignment] - mutable and compared by value

    @classmethod
    def _field_names(cls) -> tuple[str, ...]:
        return cls._fields
