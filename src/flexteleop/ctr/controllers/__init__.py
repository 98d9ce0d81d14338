"""CTR controllers: the paper's eq. (19) position exchange and the joint-space conventional one."""

from flexteleop.ctr.controllers.position_exchange import (
    ControllerCounters,
    ConventionalCtrController,
    CtrGains,
    PositionExchangeCtrController,
)

__all__ = [
    "ControllerCounters",
    "ConventionalCtrController",
    "CtrGains",
    "PositionExchangeCtrController",
]
