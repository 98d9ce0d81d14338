"""The built-in systems: the one list of the modules that register a
:class:`~flexteleop.core.system.System` in :data:`~flexteleop.core.system.SYSTEMS`.

:data:`~flexteleop.core.system.SYSTEMS` imports this module on its first lookup, so the
shared rooms (``runtime/``, ``cli/``, ``core/``, ...) never name a system. A new
built-in system adds its ``serve`` module here; a user's own system needs no entry (its
scenario's ``kind`` is ``package.module:Name``).
"""

from __future__ import annotations

import importlib

__all__ = ["BUILTIN_SYSTEM_MODULES"]

#: Modules that register one built-in system each, on import.
BUILTIN_SYSTEM_MODULES = ("flexteleop.onedof.serve", "flexteleop.ctr.serve",
                          "flexteleop.ctr5.serve")

for _module in BUILTIN_SYSTEM_MODULES:
    importlib.import_module(_module)
