"""Lazy re-exports for package ``__init__`` files (PEP 562).

A package lists its public names and the module that defines each; the module is
imported on first attribute access. This keeps ``import flexteleop`` (and importing a
system's parameters) free of numba, scipy and matplotlib.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, table: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Build ``__getattr__`` and ``__dir__`` for ``package``.

    Parameters
    ----------
    package : str
        The package's ``__name__`` (for error messages).
    table : mapping of str to str
        Public name -> fully qualified module that defines it.
    namespace : dict
        The package's ``globals()``; a loaded name is cached there so later accesses
        skip the hook.
    """

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace.get("__all__", ())) | set(table))

    return __getattr__, __dir__
