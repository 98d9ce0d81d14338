"""Analysis of models: free functions that take a model and return a result object.

Frequency-domain, passivity and stability analysis of the 1-DOF teleoperator
(docs/analysis-1dof.md): :func:`transparency`, :func:`absolute_stability`,
:func:`twoport_response`, :func:`stability_map`, :func:`stiffness_limit_vs_rate`,
:func:`palpation`. Steady-state formulas and the digital-rate scan of the simulation
engineer live in :mod:`.steady_state` and :mod:`.digital_rate`.
"""

from flexteleop.onedof.analysis.palpation import (
    JONES_HUNTER_WEBER_FRACTION,
    InclusionTissue,
    PalpationResult,
    min_detectable_ratio,
    palpation,
)
from flexteleop.onedof.analysis.passivity import (
    AbsoluteStabilityResult,
    absolute_stability,
    llewellyn,
)
from flexteleop.onedof.analysis.stability import (
    PoleResult,
    StabilityMap,
    StiffnessLimit,
    closed_loop_poles,
    max_stable_stiffness,
    stability_map,
    stiffness_limit_vs_rate,
)
from flexteleop.onedof.analysis.transparency import (
    TransparencyResult,
    transmitted_impedance,
    transparency,
)
from flexteleop.onedof.analysis.twoport import (
    TwoPortResponse,
    hybrid_from_admittance,
    twoport_response,
)
from flexteleop.onedof.linear import (
    ContinuousModel,
    DigitalModel,
    bridged_controller_matrix,
    continuous_model,
    controller_fir,
    digital_model,
    dynamic_stiffness,
    get_linear_controller,
)

__all__ = [
    "JONES_HUNTER_WEBER_FRACTION",
    "AbsoluteStabilityResult",
    "ContinuousModel",
    "DigitalModel",
    "InclusionTissue",
    "PalpationResult",
    "PoleResult",
    "StabilityMap",
    "StiffnessLimit",
    "TransparencyResult",
    "TwoPortResponse",
    "absolute_stability",
    "bridged_controller_matrix",
    "closed_loop_poles",
    "continuous_model",
    "controller_fir",
    "digital_model",
    "dynamic_stiffness",
    "get_linear_controller",
    "hybrid_from_admittance",
    "llewellyn",
    "max_stable_stiffness",
    "min_detectable_ratio",
    "palpation",
    "stability_map",
    "stiffness_limit_vs_rate",
    "transmitted_impedance",
    "transparency",
    "twoport_response",
]
