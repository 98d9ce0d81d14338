"""Simulation of the CTR teleoperator through the one fixed-rate loop.

:func:`simulate_ctr_teleop` runs :func:`flexteleop.runtime.run_loop` on a
:class:`~flexteleop.runtime.SimulatedClock`. Per controller tick of length
``h = 1/rate``: the sensor reads the slave, the master reports its position, the
controller computes its command, the master receives the force and the slave holds the
joint command over ``h`` (the simulated :class:`~flexteleop.ctr.CtrSlave` integrates
its joint drives exactly and re-solves the backbone under the tissue force).
The loop and its recorder are the spatial system's (:mod:`flexteleop.spatial.simulate`,
shared with the N-tube robot); this module keeps the tube pair's result record.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.files import write_csv, write_npz
from flexteleop.spatial.health import HealthLimits, RunHealth, RunVerdict
from flexteleop.spatial.interfaces import Array, CtrController, Master, ShapeSensor, Slave
from flexteleop.spatial.simulate import SpatialRecorder, run_spatial
from flexteleop.spatial.simulate import check_run_size as spatial_run_size

if TYPE_CHECKING:
    from flexteleop.ctr.scenario import CtrRunMetrics

__all__ = ["CtrGroundTruthRecorder", "CtrSimulationResult",
           "simulate_ctr_teleop"]


@short_repr
@dataclass(frozen=True)
class CtrSimulationResult(RunVerdict):
    """Time series of a CTR teleoperation run (time first).

    Parameters
    ----------
    t_s : ndarray, shape (n,)
        Controller tick times, s.
    master_position_m : ndarray, shape (n, 3)
        ``p``, m.
    tip_position_m : ndarray, shape (n, 3)
        True tip ``q``, m.
    measured_tip_m : ndarray, shape (n, 3)
        Tip as the sensor reported it, m.
    joints_rad_m : ndarray, shape (n, 3)
        ``[θ1, θ2, l]``: rad, rad, m (columns ``theta1_rad, theta2_rad, l_m``).
    theta_d_rad_m : ndarray, shape (n, 3)
        Joint targets ``[θ1d, θ2d, ld]``: rad, rad, m (columns ``theta1_d_rad,
        theta2_d_rad, l_d_m``).
    q_desired_m : ndarray, shape (n, 3)
        ``qd``, m.
    master_force_N : ndarray, shape (n, 3)
        Force on the master (``fs``), N.
    tip_force_N : ndarray, shape (n, 3)
        Force of the tissue on the tip ``fe``, N.
    saturated : ndarray of bool, shape (n,)
        Tick where ``qd`` (or ``p``) was outside the workspace and was saturated.
    snapshot_times_s : ndarray, shape (k,)
        Times of the backbone snapshots, s.
    snapshots_m : ndarray, shape (k, n_nodes, 3)
        True backbone positions at ``snapshot_times_s``, m.
    counters : dict
        Controller and plant event counts (ticks, saturated, model_force_clipped,
        rod_failures, contact_solves, hard_stops).
    message : str
        Summary of the run (with the health verdict if it is not ``ok``).
    health : RunHealth
        Divergence / limit-cycle verdict of :mod:`flexteleop.spatial.health`; a run that is
        not ``ok`` stops at the tick of detection (the series end there).
    """

    t_s: Array
    master_position_m: Array
    tip_position_m: Array
    measured_tip_m: Array
    joints_rad_m: Array
    theta_d_rad_m: Array
    q_desired_m: Array
    master_force_N: Array
    tip_force_N: Array
    saturated: Array
    snapshot_times_s: Array
    snapshots_m: Array
    counters: dict[str, int]
    message: str
    health: RunHealth = RunHealth("ok")

    def to_columns(self) -> dict[str, Array]:
        """The run as unit-suffixed columns, each shape (n,).

        First the paper's Fig. 11 columns ``t_s, p_x_m … q_z_m, theta1_rad, theta2_rad,
        l_m``, then the measured tip ``qm``, desired tip ``qd`` (m), master force ``fs``
        and tissue force on the tip ``fe`` (N), the joint targets and the saturation flag.
        """
        cols: dict[str, Array] = {"t_s": self.t_s}
        for sym, arr in (("p", self.master_position_m), ("q", self.tip_position_m)):
            for i, ax in enumerate("xyz"):
                cols[f"{sym}_{ax}_m"] = arr[:, i]
        cols.update(theta1_rad=self.joints_rad_m[:, 0], theta2_rad=self.joints_rad_m[:, 1],
                    l_m=self.joints_rad_m[:, 2])
        for sym, arr, unit in (("qm", self.measured_tip_m, "m"), ("qd", self.q_desired_m, "m"),
                               ("fs", self.master_force_N, "N"), ("fe", self.tip_force_N, "N")):
            for i, ax in enumerate("xyz"):
                cols[f"{sym}_{ax}_{unit}"] = arr[:, i]
        cols.update(theta1_d_rad=self.theta_d_rad_m[:, 0], theta2_d_rad=self.theta_d_rad_m[:, 1],
                    l_d_m=self.theta_d_rad_m[:, 2])
        cols["saturated_bool"] = self.saturated.astype(np.float64)
        return cols

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` to a CSV file atomically."""
        return write_csv(path, self.to_columns())

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` and the backbone snapshots (``snapshots_m``, shape
        (k, n_nodes, 3), at ``snapshot_times_s``) to a compressed NPZ atomically."""
        return write_npz(path, {**self.to_columns(), "snapshot_times_s": self.snapshot_times_s,
                                "snapshots_m": self.snapshots_m})

    # What a campaign's metrics read of a run (flexteleop.campaigns._metrics).
    def run_metrics(self, settling_fraction: float = 0.02) -> CtrRunMetrics:
        """Settling times and final errors and forces
        (:func:`flexteleop.ctr.scenario.ctr_run_metrics`)."""
        from flexteleop.ctr.scenario import ctr_run_metrics

        return ctr_run_metrics(self, settling_fraction)

    def force_ratio_1(self) -> float | None:
        """``|fs| / |fe|`` at the end of the run, dimensionless; None without contact force."""
        fe = float(np.linalg.norm(self.tip_force_N[-1]))
        if fe == 0.0:
            return None
        return float(np.linalg.norm(self.master_force_N[-1])) / fe

    def settling_time_s(self, fraction: float) -> float:
        """First time after which ``|p − q| <= fraction × step`` to the end, s (``inf``:
        never; :class:`~flexteleop.ctr.scenario.CtrRunMetrics`)."""
        return float(self.run_metrics(fraction).settling_time_s)


#: The tube pair's recorder is the spatial one (one recorder for every tube model).
CtrGroundTruthRecorder = SpatialRecorder


#: Values the recorder keeps per tick (the memory check before a run).
_FLOATS_PER_TICK = 25


def check_run_size(duration_s: float, rate_hz: float) -> float:
    """The checks :func:`simulate_ctr_teleop` makes of its length before it builds anything;
    returns the period, s.

    Raises
    ------
    ParameterError
        ``duration_s`` (s) or ``rate_hz`` (Hz) not positive, or the run's ticks would not
        fit in memory (:func:`~flexteleop._validation.check_allocation`).
    """
    return spatial_run_size(duration_s, rate_hz, _FLOATS_PER_TICK)


def simulate_ctr_teleop(
    slave: Slave,
    sensor: ShapeSensor,
    master: Master,
    controller: CtrController,
    duration_s: float,
    *,
    snapshot_times_s: Sequence[float] = (),
    divergence_bound: float = 1.0,
    progress: Progress | None = None,
    health: HealthLimits | None = None,
) -> CtrSimulationResult:
    """Run the teleoperator for ``duration_s`` seconds at the controller's rate.

    The run goes through :func:`flexteleop.runtime.run_loop` on a simulated clock: tick
    ``k`` is at ``k / rate_hz``, and the sensor and master readings the controller sees
    are stamped with that time (the parts' own time counters only drive their physics).

    Parameters
    ----------
    slave : Slave
        Plant (any :class:`~flexteleop.ctr.Slave`; its backbone tip, joints and, if it
        has ``tip_force()``, the tissue force are recorded; the controller never sees
        them).
    sensor : ShapeSensor
        Shape sensor + encoders.
    master : Master
        Master device (position source or dynamic).
    controller : CtrController
        Controller; ``controller.rate_hz`` sets the tick.
    duration_s : float
        Run length, s.
    snapshot_times_s : sequence of float
        Times (s) at which to store the true backbone (nearest tick).
    divergence_bound : float
        Raise :class:`SimulationDivergedError` if the tip leaves a ball of this radius
        (m) around the base, or the master force exceeds ``1e3 × divergence_bound`` N.
    progress : Progress, optional
        ``progress(fraction)`` every 50 ticks (:class:`~flexteleop.core.progress.Progress`).
    health : HealthLimits, optional
        Thresholds of the divergence / limit-cycle monitor
        (:class:`~flexteleop.spatial.health.HealthMonitor`). A run it flags stops at that
        tick and returns with ``result.status`` and ``result.health`` saying what
        happened, at which tick and time.

    Raises
    ------
    ParameterError
        ``duration_s``, the rate or ``divergence_bound`` not > 0, or a snapshot time not
        finite.
    SimulationDivergedError
        Non-finite or unbounded state, with the time.
    SensorError
        From the controller (see its documentation), re-raised with the tick, the time
        and the sensor's noise settings.
    ConvergenceError
        From the controller (see its documentation).
    """
    run = run_spatial(slave, sensor, master, controller, duration_s,
                      floats_per_tick=_FLOATS_PER_TICK,
                      label="CTR teleoperator", snapshot_times_s=snapshot_times_s,
                      divergence_bound=divergence_bound, progress=progress, health=health)
    v = run.v3
    return CtrSimulationResult(
        run.t_s, v["p"], v["q"], v["qm"], run.th, run.thd, v["qd"], v["fs"], v["fe"], run.sat,
        run.snapshot_times_s, run.snapshots_m, run.counters, run.message, run.health)
