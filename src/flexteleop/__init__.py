"""flexteleop: force-feedback teleoperation of flexible surgical robots.

Simulation, analysis and control of the position-exchange teleoperator of
*Position-exchange teleoperation of flexible surgical robots* (a 1-DOF flexible slave
and a concentric tube robot), in SI units throughout. Conventions (units, signs,
shapes) are in ``docs/conventions.md``.

Subpackages, by role:

``models``       1-DOF parameters, plant, environments, operator force profiles
``controllers``  1-DOF position-exchange controllers (proposed, conventional, variants)
``simulation``   1-DOF time simulation and TOML scenarios
``analysis``     steady state, two-port transparency, passivity, stability, palpation
``rod``          static Cosserat rod under tip load; curvature from measured shapes
``ctr``          concentric tube pair kinematics with closed-form inverse
``ctr_teleop``   CTR plant, shape sensor, master, tissue, controllers, simulation
``figures``      the paper's figures and the project's analyses (``flexteleop reproduce``)

The names below are importable from the top level. Those that need scipy or numba
load on first access, so ``import flexteleop`` stays fast and headless.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from flexteleop.errors import (
    ConvergenceError,
    FlexTeleopError,
    ParameterError,
    ScenarioError,
    SensorError,
    SimulationDivergedError,
    UnknownNameError,
    UnreachableTargetError,
)
from flexteleop.onedof.params import ControllerGains, MasterParams, SlaveParams, TeleoperatorParams

try:
    __version__ = version("flexteleop")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0"

# Public name -> module that defines it; loaded on first attribute access (PEP 562).
_LAZY: dict[str, str] = {
    **dict.fromkeys(
        ["LinearSpring", "UnilateralSpring", "KelvinVoigt", "Sinusoid", "Step", "Ramp",
         "Constant", "SampledForce", "Plant1DOF"],
        "flexteleop.onedof",
    ),
    **dict.fromkeys(
        ["CONTROLLERS", "ProposedController", "ConventionalController", "Measurement",
         "make_controller", "register_controller"],
        "flexteleop.onedof.controllers",
    ),
    **dict.fromkeys(
        ["simulate_1dof", "SimulationResult", "Scenario", "LoopSpec", "Continuous", "Digital"],
        "flexteleop.onedof",
    ),
    **dict.fromkeys(
        ["load_scenario", "parse_scenario", "shipped_scenarios"],
        "flexteleop.scenarios",
    ),
    "FeedforwardController": "flexteleop.onedof.controllers",
    **dict.fromkeys(
        ["transparency", "absolute_stability", "twoport_response", "stability_map",
         "stiffness_limit_vs_rate", "palpation", "InclusionTissue"],
        "flexteleop.onedof.analysis",
    ),
    **dict.fromkeys(
        ["analytic_steady_state", "measured_stiffness", "proposed_transmitted_stiffness",
         "conventional_transmitted_stiffness"],
        "flexteleop.onedof.analysis.steady_state",
    ),
    "slowest_stable_rate": "flexteleop.onedof.analysis.digital_rate",
    **dict.fromkeys(
        ["Rod", "RodSolution", "RodSolver", "solve_rod", "estimate_curvature",
         "CurvatureEstimate", "CurvatureEstimator", "compare_one_pass", "tube_stiffness"],
        "flexteleop.mechanics.rod",
    ),
    **dict.fromkeys(
        ["TubeRobot"],
        "flexteleop.mechanics.tubes.torsional",
    ),
    **dict.fromkeys(
        ["PairTube", "TubePair", "JointLimits", "forward_kinematics", "inverse_kinematics",
         "backbone"],
        "flexteleop.mechanics.tubes.pair",
    ),
    **dict.fromkeys(
        ["simulate_ctr_teleop", "PositionExchangeCtrController", "ConventionalCtrController",
         "CtrSlave", "BackboneShapeSensor", "CtrScenario"],
        "flexteleop.ctr",
    ),
}

__all__ = [
    "ControllerGains",
    "ConvergenceError",
    "FlexTeleopError",
    "MasterParams",
    "ParameterError",
    "ScenarioError",
    "SensorError",
    "SimulationDivergedError",
    "SlaveParams",
    "TeleoperatorParams",
    "UnknownNameError",
    "UnreachableTargetError",
    "__version__",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'flexteleop' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later accesses skip this hook
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
