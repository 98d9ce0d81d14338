"""Moved to :mod:`flexteleop.spatial.controllers` (re-exported here for one release)."""

from flexteleop.spatial.controllers.base import Ctr5Command, Ctr5Counters, Ctr5Gains
from flexteleop.spatial.controllers.conventional import Ctr5Conventional
from flexteleop.spatial.controllers.position_exchange import Ctr5PositionExchange

__all__ = ["Ctr5Command", "Ctr5Conventional", "Ctr5Counters", "Ctr5Gains",
           "Ctr5PositionExchange"]
