"""ctr5 controllers: the paper's position exchange on the N-tube model and the rival."""

from flexteleop.ctr5.controllers.position_exchange import (
    Ctr5Command,
    Ctr5Conventional,
    Ctr5Counters,
    Ctr5Gains,
    Ctr5PositionExchange,
)

__all__ = ["Ctr5Command", "Ctr5Conventional", "Ctr5Counters", "Ctr5Gains",
           "Ctr5PositionExchange"]
