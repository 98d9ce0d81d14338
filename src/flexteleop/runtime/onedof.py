"""Moved to :mod:`flexteleop.onedof.tick` (the 1-DOF system owns its loop roles).

This re-export keeps ``from flexteleop.runtime.onedof import ...`` working for one
release. It resolves names on first access (:func:`~flexteleop.core.lazy.lazy_exports`), so
the runtime package itself never imports a system (``tests/package/test_layers.py``).
"""

from __future__ import annotations

from flexteleop.core.lazy import lazy_exports

_NAMES = ("OneDofCommand", "OneDofController", "OneDofMaster", "OneDofReading",
          "OneDofRecorder", "OneDofSensor", "OneDofSlave", "simulate_1dof_loop")
_LAZY = dict.fromkeys(_NAMES, "flexteleop.onedof.tick")
__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
