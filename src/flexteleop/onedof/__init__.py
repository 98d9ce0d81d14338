"""The 1-DOF flexible teleoperator of the paper's Secs. II–III.

Same file names as every system (``docs/architecture.md``): ``params`` (frozen
parameters, paper symbols), ``plant`` (eqs. 1–2), ``environment``, ``operator``,
``sensor``, ``controllers/`` (eqs. 3–5 and variants), ``linear`` (the one linear
closed-loop model), ``closed_loop`` and ``simulate`` (time simulation), ``scenario``
(TOML files) and ``analysis/`` (steady state, two-port, passivity, stability,
palpation).

Names load on first access, so importing the parameters stays light.
"""

from __future__ import annotations

from flexteleop.core.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "ENVIRONMENTS": "flexteleop.onedof.environment",
    "ContactLaw": "flexteleop.onedof.environment",
    "Environment1DOF": "flexteleop.onedof.environment",
    "FreeSpace1DOF": "flexteleop.onedof.environment",
    "KelvinVoigt": "flexteleop.onedof.environment",
    "LinearSpring": "flexteleop.onedof.environment",
    "UnilateralSpring": "flexteleop.onedof.environment",
    "make_environment": "flexteleop.onedof.environment",
    "OPERATORS": "flexteleop.operators",
    "Constant": "flexteleop.operators",
    "OperatorForce": "flexteleop.operators",
    "Ramp": "flexteleop.operators",
    "SampledForce": "flexteleop.operators",
    "Sinusoid": "flexteleop.operators",
    "Step": "flexteleop.operators",
    "make_operator": "flexteleop.operators",
    "PAPER_PARAMETER_NAMES": "flexteleop.onedof.params",
    "ControllerGains": "flexteleop.onedof.params",
    "MasterParams": "flexteleop.onedof.params",
    "SlaveParams": "flexteleop.onedof.params",
    "TeleoperatorParams": "flexteleop.onedof.params",
    "INPUT_NAMES": "flexteleop.onedof.plant",
    "STATE_NAMES": "flexteleop.onedof.plant",
    "Plant1DOF": "flexteleop.onedof.plant",
    "ContinuousClosedLoop": "flexteleop.onedof.closed_loop",
    "DigitalClosedLoop": "flexteleop.onedof.closed_loop",
    "PiecewiseAffineMap": "flexteleop.onedof.closed_loop",
    "continuous_closed_loop": "flexteleop.onedof.closed_loop",
    "digital_closed_loop": "flexteleop.onedof.closed_loop",
    "discretize_foh": "flexteleop.onedof.closed_loop",
    "Scenario": "flexteleop.onedof.scenario",
    "parse_1dof_scenario": "flexteleop.onedof.scenario",
    "measure": "flexteleop.onedof.sensor",
    "measure_positions": "flexteleop.onedof.sensor",
    "DIVERGENCE_BOUND": "flexteleop.onedof.simulate",
    "SimulationResult": "flexteleop.onedof.simulate",
    "LoopSpec": "flexteleop.onedof.spec",
    "Continuous": "flexteleop.onedof.spec",
    "Digital": "flexteleop.onedof.spec",
    "delay_samples": "flexteleop.onedof.spec",
    "simulate_1dof": "flexteleop.onedof.simulate",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
