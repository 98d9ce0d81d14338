"""Read-only alias properties for renamed result fields (kept for one release).

The rod and tube solutions name their arrays with their unit (``positions_m``,
``internal_force_N``, ...; docs/conventions.md, "Units"). The old names stay readable as
properties that return the same array, so code written against them keeps working;
they are documented as deprecated and will be removed in a later release. They do not
warn: the test suite runs with ``-W error`` and the callers are being moved over.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["deprecated_alias", "deprecated_aliases"]

T = TypeVar("T", bound=type)


def deprecated_alias(new_name: str) -> Any:
    """A read-only property returning ``self.<new_name>`` (the same object, no copy).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class R:
    ...     positions_m: float
    ...     positions = deprecated_alias("positions_m")
    >>> R(1.0).positions
    1.0
    """

    def get(self: object) -> Any:
        return getattr(self, new_name)

    return property(get, doc=f"Deprecated alias of :attr:`{new_name}` (read-only).")


def deprecated_aliases(**table: str) -> Callable[[T], T]:
    """Class decorator: one :func:`deprecated_alias` property per ``old="new"`` entry.

    Raises
    ------
    TypeError
        If the class already has an attribute named like an alias (it would be hidden).

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> @deprecated_aliases(positions="positions_m", s="s_m")
    ... @dataclass(frozen=True)
    ... class R:
    ...     positions_m: float
    ...     s_m: float
    >>> R(1.0, 2.0).positions, R(1.0, 2.0).s
    (1.0, 2.0)
    """

    def add(cls: T) -> T:
        for old, new in table.items():
            if old in vars(cls):
                raise TypeError(f"{cls.__name__}.{old} exists; it cannot be an alias of {new}")
            setattr(cls, old, deprecated_alias(new))
        return cls

    return add
