"""The N-tube torsional robot as a :class:`~flexteleop.core.system.System` (kind ``"ctr5"``).

The loop parts of a :class:`~flexteleop.ctr5.scenario.Ctr5Scenario` for a clock, its
safety binding (:class:`~flexteleop.spatial.serve.JointBinding` on the robot's J joints
``[α_1 … α_N, β_g …]``), the master a simulated device plays (the scenario's
step-then-circle position source from the slave's initial tip) and the outputs of
``flexteleop run``. Registered in :data:`~flexteleop.core.system.SYSTEMS` on import.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from flexteleop.core.interfaces import Clock
from flexteleop.core.system import (
    SYSTEMS,
    LoopParts,
    RunOutputs,
    SafetyLimits,
)
from flexteleop.spatial.serve import JointBinding, ScenarioRateSystem, joint_speed_limits

__all__ = ["Ctr5System", "joint_columns"]


def joint_columns(robot: Any) -> list[str]:
    """Unit-suffixed log names of a robot's joints: ``alpha_1_rad`` …, ``beta_1_m`` …."""
    n = robot.n_tubes
    return [f"{name}_rad" if i < n else f"{name}_m" for i, name in enumerate(robot.joint_names)]


class Ctr5System(ScenarioRateSystem):
    """The torsionally compliant N-tube robot (:class:`~flexteleop.core.system.System`)."""

    name = "ctr5"
    description = "N-tube torsional robot, J joints (the 5-DOF fig5 robot)"

    def loop_parts(self, scenario: Any, clock: Clock, limits: SafetyLimits) -> LoopParts:
        """The scenario's slave, sensor and controller at the clock's rate; the hold PD
        uses the controller's own joint gains."""
        rate = 1.0 / clock.period_s
        slave, sensor, _, ctrl = dataclasses.replace(scenario, rate_hz=rate).build()
        robot = slave.robot
        rotations = [i < robot.n_tubes for i in range(robot.n_joints)]
        binding = JointBinding(ctrl.gains.kc3, ctrl.gains.kc4,
                               joint_speed_limits(limits, rotations), clock.period_s, limits,
                               joint_columns(robot))
        tip0 = np.asarray(slave.backbone().positions[-1], dtype=np.float64)
        return LoopParts(slave, sensor, ctrl, binding, rate, tip0)

    def device_master(self, scenario: Any, time_source: Any) -> Any:
        """The scenario's master (a position source; the force is felt, not obeyed)."""
        return scenario.build()[2]

    def run(self, scenario: Any, progress: Callable[[float], None] | None = None
            ) -> RunOutputs:
        """Simulate; the columns, summary and tracking plot
        (:meth:`~flexteleop.ctr5.scenario.Ctr5Scenario.compute_outputs`)."""
        columns, summary, png, message = scenario.compute_outputs()
        return RunOutputs(columns, summary, png, message, seed=scenario.sensor.get("seed"))


SYSTEMS.add(Ctr5System.name, Ctr5System())
