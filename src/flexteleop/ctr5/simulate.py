"""Simulation of the ctr5 teleoperator through the one fixed-rate loop.

:func:`simulate_ctr5_teleop` runs the spatial system's one loop and recorder
(:func:`flexteleop.spatial.simulate.run_spatial`, as :func:`flexteleop.ctr.simulate_ctr_teleop`
does for the tube pair); this module keeps the N-tube result record.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.files import write_csv
from flexteleop.spatial.health import HealthLimits, RunHealth, RunVerdict
from flexteleop.spatial.interfaces import Array, Master, ShapeSensor, Slave
from flexteleop.spatial.simulate import SpatialRecorder, run_spatial
from flexteleop.spatial.simulate import check_run_size as spatial_run_size

__all__ = ["Ctr5Recorder", "Ctr5SimulationResult", "simulate_ctr5_teleop"]


@short_repr
@dataclass(frozen=True)
class Ctr5SimulationResult(RunVerdict):
    """Time series of a ctr5 run (time first).

    Attributes
    ----------
    t_s : (n,) s
    master_position_m, tip_position_m, measured_tip_m, q_desired_m : (n, 3) m
    joints_rad_m, theta_d_rad_m : (n, J) joints and joint targets in the order of
        ``joint_names``: rad for the rotations ``alpha_*``, m for the translations
        (columns ``<name>_rad`` / ``<name>_m`` and ``<name>_d_rad`` / ``<name>_d_m``)
    master_force_N, tip_force_N : (n, 3) N
    saturated, unstable_limited : (n,) bool
    stability_margin : (n,) last controller margin, dimensionless (1 at the tip,
        <= 0 unstable; nan before the first check)
    joint_names : list of str
    counters : dict
    message : str
        Summary of the run (``"stopped, <verdict>; …"`` if the health verdict is not ``ok``).
    health : RunHealth
        Divergence / limit-cycle verdict of :mod:`flexteleop.spatial.health`; a run that
        is not ``ok`` stops at the tick of detection (the series end there).
    """

    t_s: Array
    master_position_m: Array
    tip_position_m: Array
    measured_tip_m: Array
    q_desired_m: Array
    joints_rad_m: Array
    theta_d_rad_m: Array
    master_force_N: Array
    tip_force_N: Array
    saturated: Array
    unstable_limited: Array
    stability_margin: Array
    joint_names: list[str]
    counters: dict[str, int]
    message: str
    health: RunHealth = RunHealth("ok")

    def to_columns(self) -> dict[str, Array]:
        """Unit-suffixed columns, each (n,)."""
        cols: dict[str, Array] = {"t_s": self.t_s}
        for sym, arr, unit in (("p", self.master_position_m, "m"),
                               ("q", self.tip_position_m, "m"),
                               ("qm", self.measured_tip_m, "m"), ("qd", self.q_desired_m, "m"),
                               ("fs", self.master_force_N, "N"), ("fe", self.tip_force_N, "N")):
            for i, ax in enumerate("xyz"):
                cols[f"{sym}_{ax}_{unit}"] = arr[:, i]
        for j, name in enumerate(self.joint_names):
            unit = "rad" if name.startswith("alpha") else "m"
            cols[f"{name}_{unit}"] = self.joints_rad_m[:, j]
            cols[f"{name}_d_{unit}"] = self.theta_d_rad_m[:, j]
        cols["tip_error_m"] = self.tip_error_m
        cols["saturated_bool"] = self.saturated.astype(np.float64)
        cols["unstable_limited_bool"] = self.unstable_limited.astype(np.float64)
        return cols

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` atomically."""
        return write_csv(path, self.to_columns())


#: The N-tube recorder is the spatial one (one recorder for every tube model).
Ctr5Recorder = SpatialRecorder


def check_ctr5_run_size(duration_s: float, rate_hz: float, n_joints: int) -> float:
    """The checks :func:`simulate_ctr5_teleop` makes of its length before it builds
    anything; returns the period, s.

    Raises
    ------
    ParameterError
        ``duration_s`` (s) or ``rate_hz`` (Hz) not positive, or the run's ticks would not
        fit in memory (:func:`~flexteleop._validation.check_allocation`).
    """
    return spatial_run_size(duration_s, rate_hz, _floats_per_tick(n_joints),
                            "shorten the duration or lower rate_hz")


def _floats_per_tick(n_joints: int) -> int:
    # recorded per tick: six 3-vectors, joints and targets, flags, margin and time
    return 18 + 2 * n_joints + 4


def simulate_ctr5_teleop(slave: Slave, sensor: ShapeSensor, master: Master, controller: Any,
                         duration_s: float, *, divergence_bound: float = 1.0,
                         progress: Progress | None = None, health: HealthLimits | None = None
                         ) -> Ctr5SimulationResult:
    """Run the ctr5 teleoperator for ``duration_s`` s at ``controller.rate_hz``.

    Parameters
    ----------
    slave : Slave
        e.g. :class:`~flexteleop.ctr5.plant.Ctr5Slave`.
    sensor : ShapeSensor
        e.g. :class:`~flexteleop.ctr5.sensor.TubeShapeSensor`.
    master : Master
    controller : a ctr5 controller (``rate_hz``, ``reset``, ``step``).
    duration_s : float
        Run length, s.
    divergence_bound : float
        See :class:`Ctr5Recorder`.
    progress : callable, optional
        ``progress(fraction)`` (:class:`~flexteleop.core.progress.Progress`).
    health : HealthLimits, optional
        Thresholds of the divergence / limit-cycle monitor
        (:class:`~flexteleop.spatial.health.HealthMonitor`, fed the ground truth; the
        rotation joints are the robot's first ``n_tubes`` joints ``alpha_*``, or all but
        the last for a slave without a ``robot``). A run it flags stops at that tick and
        returns with ``result.status`` and ``result.health`` saying what happened, at
        which tick and time; the message starts with ``"stopped, "``.

    Raises
    ------
    SimulationDivergedError
        Unbounded or non-finite run, or the plant snapped (with the time).
    ParameterError
        ``duration_s × rate_hz`` ticks would not fit in memory
        (:func:`~flexteleop._validation.check_allocation`).
    """
    nj = int(np.asarray(slave.joint_positions()).size)
    robot = getattr(slave, "robot", None)
    names = list(getattr(robot, "joint_names", [f"joint_{j + 1}" for j in range(nj)]))
    n_rot = int(getattr(robot, "n_tubes", max(nj - 1, 0)))
    run = run_spatial(slave, sensor, master, controller, duration_s,
                      floats_per_tick=_floats_per_tick(nj), label="ctr5 teleoperator",
                      divergence_bound=divergence_bound, progress=progress, health=health,
                      monitor_options={"n_joints": nj, "rotations": n_rot,
                                       "rotation_names": names[:n_rot]},
                      allocation_hint="shorten the duration or lower rate_hz",
                      reword_sensor_errors=False)
    v = run.v3
    return Ctr5SimulationResult(run.t_s, v["p"], v["q"], v["qm"], v["qd"], run.th, run.thd,
                                v["fs"], v["fe"], run.sat, run.lim, run.margin, names,
                                run.counters, run.message, run.health)
