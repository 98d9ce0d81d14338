"""Moved to :mod:`flexteleop.spatial.controllers` (re-exported here for one release)."""

from flexteleop.mechanics.rod import RodSolver
from flexteleop.spatial.controllers.base import ControllerCounters, CtrGains
from flexteleop.spatial.controllers.conventional import ConventionalCtrController
from flexteleop.spatial.controllers.position_exchange import (
    MAX_FORCE_FACTOR,
    PositionExchangeCtrController,
)

__all__ = ["MAX_FORCE_FACTOR", "ControllerCounters", "ConventionalCtrController", "CtrGains",
           "PositionExchangeCtrController", "RodSolver"]
