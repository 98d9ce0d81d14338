"""The concentric tube pair as a :class:`~flexteleop.core.system.System` (kind ``"ctr"``).

The loop parts of a :class:`~flexteleop.ctr.scenario.CtrScenario` for a clock, its
safety binding (:class:`~flexteleop.spatial.serve.JointBinding` on ``[θ1, θ2, l]``), the
master a simulated device plays (the scenario's own, from the slave's initial tip) and
the outputs of ``flexteleop run``. Registered in :data:`~flexteleop.core.system.SYSTEMS`
on import.
"""

from __future__ import annotations

import dataclasses
import math
import time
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
from flexteleop.errors import SimulationDivergedError
from flexteleop.spatial.serve import JointBinding, ScenarioRateSystem, joint_speed_limits

__all__ = ["CtrSystem"]

#: Log names of the pair's joints ``[θ1, θ2, l]``.
JOINT_COLUMNS = ("theta1_rad", "theta2_rad", "l_m")


def _finite_or_none(x: float) -> float | None:
    """JSON has no inf: a settling time that never happened is ``null``."""
    return float(x) if math.isfinite(x) else None


def _run_summary(sc: Any, res: Any, wall_time_s: float) -> dict[str, Any]:
    """The JSON summary of a tube-pair ``flexteleop run`` (``docs/outputs.md``)."""
    from flexteleop.ctr.scenario import ctr_run_metrics

    m = ctr_run_metrics(res, sc.settling_fraction)
    return {
        "scenario": sc.name,
        "kind": "ctr",
        "description": sc.description,
        "source": sc.source,
        "controller": sc.controller,
        "rate_hz": sc.rate_hz,
        "environment": type(sc.environment).__name__,
        "master": sc.master.type,
        "duration_s": float(res.t_s[-1]),
        "n_ticks": int(res.t_s.size),
        "status": res.status,
        "message": res.message,
        "wall_time_s": wall_time_s,
        "step_m": m.step_m,
        "settling_fraction_1": sc.settling_fraction,
        "settling_band_m": m.settling_band_m,
        "settling_time_s": _finite_or_none(m.settling_time_s),
        "tip_settling_time_s": _finite_or_none(m.tip_settling_time_s),
        "final_tip_error_m": m.final_tip_error_m,
        "max_tip_error_m": m.max_tip_error_m,
        "final_tip_force_N": m.final_tip_force_N,
        "max_tip_force_N": m.max_tip_force_N,
        "final_master_force_N": m.final_master_force_N,
        "final": {"p_m": res.master_position_m[-1].tolist(), "q_m": res.tip_position_m[-1].tolist(),
                  "joints": res.joints_rad_m[-1].tolist(), "fs_N": res.master_force_N[-1].tolist(),
                  "fe_N": res.tip_force_N[-1].tolist()},
        "counters": dict(res.counters),
        "initial_joints": list(sc.joints),
        "gains": sc.gains.as_dict(),
    }


class CtrSystem(ScenarioRateSystem):
    """The tube pair of Sec. IV (:class:`~flexteleop.core.system.System`)."""

    name = "ctr"
    description = "concentric tube pair, 3 joints (Sec. IV)"

    def loop_parts(self, scenario: Any, clock: Clock, limits: SafetyLimits) -> LoopParts:
        """The scenario's slave, sensor and controller at the clock's rate."""
        rate = 1.0 / clock.period_s
        sc = dataclasses.replace(scenario, rate_hz=rate)
        setup = sc.build()
        tip0 = np.asarray(setup.slave.backbone().positions[-1], dtype=np.float64)
        binding = JointBinding(sc.gains.kc3, sc.gains.kc4,
                               joint_speed_limits(limits, (True, True, False)), clock.period_s,
                               limits, JOINT_COLUMNS)
        return LoopParts(setup.slave, setup.sensor, setup.controller, binding, rate, tip0)

    def device_master(self, scenario: Any, time_source: Any) -> Any:
        """The scenario's master, starting at the free slave's initial tip."""
        from flexteleop.ctr.plant import CtrSlave

        slave = CtrSlave(scenario.pair, np.asarray(scenario.joints), n_nodes=scenario.n_nodes)
        return scenario.master.build(np.asarray(slave.backbone().positions[-1]))

    def run(self, scenario: Any, progress: Callable[[float], None] | None = None
            ) -> RunOutputs:
        """Simulate; the columns, backbone snapshots (NPZ only), summary and plot.

        Raises
        ------
        SimulationDivergedError
            The run's health is not ``ok`` (divergence, limit cycle), naming the time.
        """
        from flexteleop.plotting._axes import figure_png
        from flexteleop.plotting.ctr_run import plot_ctr_run

        t0 = time.perf_counter()
        res = scenario.run(progress=progress)
        wall = time.perf_counter() - t0
        if res.status != "ok":
            raise SimulationDivergedError(f"{scenario.name}: {res.health.describe()}",
                                          res.health.time_s)
        title = f"{scenario.name}: {scenario.description}" if scenario.description else (
            scenario.name)
        return RunOutputs(res.to_columns(), _run_summary(scenario, res, wall),
                          figure_png(plot_ctr_run(res, title=title)),
                          f"{res.message}; {wall:.3g} s",
                          {"snapshot_times_s": res.snapshot_times_s,
                           "snapshots_m": res.snapshots_m}, scenario.sensor.seed)


SYSTEMS.add(CtrSystem.name, CtrSystem())
