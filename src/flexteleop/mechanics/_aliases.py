"""Read-only alias properties for renamed result fields (kept for one release).

The rod and tube solutions name their arrays with their unit (``positions_m``,
``internal_force_N``, ...; docs/conventions.md, "Units"). The old names stay readable as
properties that return the same array, so code written against them keeps working;
they are documented as deprecated and will be removed in a later release. They do not
warn: the test suite runs with ``-W error`` and the callers are being moved over.
"""

from __future__ import annotations

from typing import Any

__all__ = ["deprecated_alias"]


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
