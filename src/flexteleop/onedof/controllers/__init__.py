"""1-DOF controllers: proposed, conventional and feed-forward position exchange,
continuous and digital.

See ``docs/controllers-1dof.md`` for the exact definitions. Controllers see only a
:class:`Measurement`; add a variant with one :class:`ControllerBase` subclass decorated
with :func:`register_controller`.
"""

from flexteleop.onedof.controllers.base import (
    CONTINUOUS_MEASUREMENT_NAMES,
    CONTROLLERS,
    DIGITAL_MEASUREMENT_NAMES,
    ContinuousController,
    ContinuousControllerLTI,
    ControllerBase,
    DigitalController,
    DigitalControllerLTI,
    Measurement,
    get_controller_class,
    make_controller,
    register_controller,
)
from flexteleop.onedof.controllers.feedforward import FeedforwardController
from flexteleop.onedof.controllers.position_exchange import (
    ConventionalController,
    ProposedController,
)

__all__ = [
    "CONTINUOUS_MEASUREMENT_NAMES",
    "CONTROLLERS",
    "DIGITAL_MEASUREMENT_NAMES",
    "ContinuousController",
    "ContinuousControllerLTI",
    "ControllerBase",
    "ConventionalController",
    "DigitalController",
    "DigitalControllerLTI",
    "FeedforwardController",
    "Measurement",
    "ProposedController",
    "get_controller_class",
    "make_controller",
    "register_controller",
]
