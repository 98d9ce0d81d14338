"""Position-exchange teleoperation of a concentric tube robot (paper Sec. IV-D/E).

Parts, each replaceable through a Protocol (see ``docs/ctr-teleop.md``):

* plant: :class:`CtrSlave` (joint drives + Cosserat backbone + tissue contact);
* sensor: :class:`BackboneShapeSensor` (backbone stations + joint encoders);
* master: :class:`PositionSourceMaster`, :class:`DynamicMaster`;
* environment: :class:`CtrFreeSpace`, :class:`PlaneTissue`, :class:`SphereTissue` with
  :class:`UniformStiffness` or :class:`InclusionStiffness`;
* controllers: :class:`PositionExchangeCtrController` (the paper's),
  :class:`ConventionalCtrController` (joint-space position exchange);
* analysis: :func:`simulate_ctr_teleop` (with the run-health monitor
  :class:`HealthMonitor`), :func:`steady_state`, :func:`transmitted_stiffness`,
  :func:`felt_stiffness`, :func:`palpation_scan`;
* scenario files (``kind = "ctr"``): :class:`CtrScenario`, :func:`parse_ctr_scenario`,
  :func:`ctr_result_columns`, :func:`ctr_run_metrics` (load them with
  :func:`flexteleop.scenarios.load_scenario`; format in ``docs/scenarios.md``).
"""

from __future__ import annotations

from flexteleop.ctr.analysis.palpation import (
    JONES_HUNTER_THRESHOLD,
    FeltStiffness,
    PalpationScan,
    PalpationSurvey,
    felt_stiffness,
    palpation_scan,
    palpation_survey,
)
from flexteleop.ctr.analysis.steady_state import (
    CtrSteadyState,
    StiffnessResult,
    steady_state,
    transmitted_stiffness,
)
from flexteleop.ctr.plant import (
    CtrSlave,
    JointDynamics,
    MasslessJoints,
    SlaveState,
    euler_buckling_load,
)
from flexteleop.ctr.scenario import (
    CtrRunMetrics,
    CtrScenario,
    ctr_result_columns,
    ctr_run_metrics,
    parse_ctr_scenario,
    waypoint_trajectory,
)
from flexteleop.ctr.simulate import CtrSimulationResult, simulate_ctr_teleop
from flexteleop.mechanics.tubes.model import IKChoice, kinematic_tip, solve_ik_nearest
from flexteleop.spatial.controllers import (
    ControllerCounters,
    ConventionalCtrController,
    CtrGains,
    PositionExchangeCtrController,
)
from flexteleop.spatial.environment import (
    CtrFreeSpace,
    InclusionStiffness,
    PlaneTissue,
    SphereTissue,
    StiffnessMap,
    UniformStiffness,
)
from flexteleop.spatial.health import HealthLimits, HealthMonitor, RunHealth
from flexteleop.spatial.interfaces import (
    Contact,
    CtrCommand,
    CtrController,
    Environment,
    JointCommand,
    Master,
    MasterReading,
    ShapeReading,
    ShapeSensor,
    Slave,
    SlaveBackbone,
)
from flexteleop.spatial.master import DynamicMaster, PositionSourceMaster, step_trajectory
from flexteleop.spatial.metrics import settling_time
from flexteleop.spatial.sensor import BackboneShapeSensor, validate_reading

__all__ = [
    "JONES_HUNTER_THRESHOLD",
    "BackboneShapeSensor",
    "Contact",
    "ControllerCounters",
    "ConventionalCtrController",
    "CtrCommand",
    "CtrController",
    "CtrFreeSpace",
    "CtrGains",
    "CtrRunMetrics",
    "CtrScenario",
    "CtrSimulationResult",
    "CtrSlave",
    "DynamicMaster",
    "Environment",
    "FeltStiffness",
    "HealthLimits",
    "HealthMonitor",
    "IKChoice",
    "InclusionStiffness",
    "JointCommand",
    "JointDynamics",
    "MasslessJoints",
    "Master",
    "MasterReading",
    "PalpationScan",
    "PalpationSurvey",
    "PlaneTissue",
    "PositionExchangeCtrController",
    "PositionSourceMaster",
    "RunHealth",
    "ShapeReading",
    "ShapeSensor",
    "Slave",
    "SlaveBackbone",
    "SlaveState",
    "SphereTissue",
    "CtrSteadyState",
    "StiffnessMap",
    "StiffnessResult",
    "UniformStiffness",
    "ctr_result_columns",
    "ctr_run_metrics",
    "euler_buckling_load",
    "felt_stiffness",
    "kinematic_tip",
    "palpation_scan",
    "palpation_survey",
    "parse_ctr_scenario",
    "settling_time",
    "simulate_ctr_teleop",
    "solve_ik_nearest",
    "steady_state",
    "step_trajectory",
    "transmitted_stiffness",
    "validate_reading",
    "waypoint_trajectory",
]
