"""The spatial controllers, one package for both tube models.

* :mod:`~flexteleop.spatial.controllers.base`: gains, counters, the command and the base
  classes (eq. (19) once);
* :mod:`~flexteleop.spatial.controllers.position_exchange`: the paper's controller
  (:class:`PositionExchangeCtrController`, :class:`Ctr5PositionExchange`);
* :mod:`~flexteleop.spatial.controllers.conventional`: the joint-space rival
  (:class:`ConventionalCtrController`, :class:`Ctr5Conventional`);
* :mod:`~flexteleop.spatial.controllers._kernels`: their compiled kernels.
"""

from flexteleop.spatial.controllers.base import (
    ControllerCounters,
    Ctr5Command,
    Ctr5Counters,
    Ctr5Gains,
    CtrGains,
    SpatialController,
    SpatialGains,
    TickCounters,
)
from flexteleop.spatial.controllers.conventional import ConventionalCtrController, Ctr5Conventional
from flexteleop.spatial.controllers.position_exchange import (
    Ctr5PositionExchange,
    PositionExchangeCtrController,
)

__all__ = ["ControllerCounters", "ConventionalCtrController", "Ctr5Command", "Ctr5Conventional",
           "Ctr5Counters", "Ctr5Gains", "Ctr5PositionExchange", "CtrGains",
           "PositionExchangeCtrController", "SpatialController", "SpatialGains",
           "TickCounters"]
