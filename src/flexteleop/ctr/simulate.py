"""Simulation of the CTR teleoperator through the one fixed-rate loop.

:func:`simulate_ctr_teleop` runs :func:`flexteleop.runtime.run_loop` on a
:class:`~flexteleop.runtime.SimulatedClock`. Per controller tick of length
``h = 1/rate``: the sensor reads the slave, the master reports its position, the
controller computes its command, the master receives the force and the slave holds the
joint command over ``h`` (the simulated :class:`~flexteleop.ctr.CtrSlave` integrates
its joint drives exactly and re-solves the backbone under the tissue force).
:class:`CtrGroundTruthRecorder` stores each tick in preallocated arrays; it needs only
the :class:`~flexteleop.ctr.Slave` Protocol (plus ``tip_force()`` and ``counters`` when
the slave has them).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flexteleop._validation import as_finite_array, check_allocation, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.errors import SensorError, SimulationDivergedError
from flexteleop.files import write_csv, write_npz
from flexteleop.runtime.clock import ClockStamped as _Stamped
from flexteleop.runtime.clock import SimulatedClock
from flexteleop.runtime.loop import run_loop
from flexteleop.spatial.health import (
    HealthLimits,
    HealthMonitor,
    RunHealth,
    RunVerdict,
    sensor_failure,
)
from flexteleop.spatial.interfaces import (
    Array,
    CtrCommand,
    CtrController,
    Master,
    ShapeReading,
    ShapeSensor,
    Slave,
)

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


class CtrGroundTruthRecorder:
    """Records a CTR run tick by tick into preallocated arrays (a loop Recorder).

    Parameters
    ----------
    n_ticks : int
        Rows to allocate.
    snapshot_ticks : mapping of int to float
        Tick index -> requested time (s) at which to store the true backbone.
    divergence_bound : float
        Raise :class:`SimulationDivergedError` if the true tip leaves a ball of this
        radius (m) around the base, or the master force exceeds ``1e3 × divergence_bound``
        N, or a recorded signal is not finite.
    monitor : HealthMonitor, optional
        Divergence / limit-cycle monitor; its first verdict is kept in ``verdict``
        (the loop's ``should_stop`` then ends the run).
    """

    _KEYS = ("p", "q", "qm", "th", "thd", "qd", "fs", "fe")

    def __init__(self, n_ticks: int, snapshot_ticks: dict[int, float] | None = None,
                 divergence_bound: float = 1.0, monitor: HealthMonitor | None = None) -> None:
        self.rec = {k: np.zeros((n_ticks, 3)) for k in self._KEYS}
        self.monitor = monitor
        self.verdict: RunHealth | None = None
        self.ticks = 0
        self.saturated = np.zeros(n_ticks, dtype=bool)
        self.snapshot_ticks = dict(snapshot_ticks or {})
        self.snapshot_times: list[float] = []
        self.snapshots: list[Array] = []
        self.divergence_bound = float(divergence_bound)

    def record(self, k: int, t: float, master: MasterReading, reading: ShapeReading,
               command: CtrCommand, plant: Slave) -> None:
        """Row ``k``; checks that the run stays finite and bounded."""
        rec = self.rec
        bb = plant.backbone()
        tip = bb.positions[-1]
        tip_force = getattr(plant, "tip_force", None)
        rec["p"][k], rec["q"][k], rec["qm"][k] = master.position, tip, reading.tip
        rec["th"][k] = plant.joint_positions()
        rec["thd"][k], rec["qd"][k] = command.joints.theta_d, command.q_desired
        rec["fs"][k] = command.master_force
        rec["fe"][k] = tip_force() if tip_force is not None else 0.0
        self.saturated[k] = command.saturated
        if k in self.snapshot_ticks:
            self.snapshot_times.append(float(t))
            self.snapshots.append(np.array(bb.positions, dtype=np.float64))
        finite = all(np.all(np.isfinite(rec[key][k])) for key in rec)
        if not finite:
            raise SimulationDivergedError("non-finite signal in the CTR teleoperator", t)
        q_norm = float(np.linalg.norm(rec["q"][k]))
        f_norm = float(np.linalg.norm(command.master_force))
        if q_norm > self.divergence_bound or f_norm > 1e3 * self.divergence_bound:
            raise SimulationDivergedError(
                f"CTR teleoperator left its bounded region (|q| = {q_norm:.3g} m,"
                f" |fs| = {f_norm:.3g} N)",
                t,
            )
        self.ticks = k + 1
        if self.monitor is not None and self.verdict is None:
            self.verdict = self.monitor.update(k, t, master.position, tip, rec["th"][k])


def check_run_size(duration_s: float, rate_hz: float) -> float:
    """The checks :func:`simulate_ctr_teleop` makes of its length before it builds anything;
    returns the period, s.

    Raises
    ------
    ParameterError
        ``duration_s`` (s) or ``rate_hz`` (Hz) not positive, or the run's ticks would not
        fit in memory (:func:`~flexteleop._validation.check_allocation`).
    """
    duration_s = check_positive("duration_s", duration_s)
    h = 1.0 / check_positive("rate_hz", rate_hz)
    check_allocation("duration_s", duration_s / h + 1, 25, hint="shorten the duration")
    return h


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
    h = check_run_size(duration_s, controller.rate_hz)
    n = int(round(duration_s / h)) + 1
    check_positive("divergence_bound", divergence_bound)
    snap_times = as_finite_array("snapshot_times_s", list(snapshot_times_s), (None,))
    snap_idx = {min(n - 1, max(0, int(round(ts / h)))): float(ts) for ts in snap_times}
    monitor = HealthMonitor(1.0 / h, n, health,
                            position_noise=float(getattr(sensor, "position_noise", 0.0)))
    recorder = CtrGroundTruthRecorder(n, snap_idx, divergence_bound, monitor)
    clock = SimulatedClock(h)
    try:
        loop = run_loop(master=_Stamped(master, clock), sensor=_Stamped(sensor, clock),
                        plant=slave, controller=controller, clock=clock, n_ticks=n,
                        recorder=recorder, should_stop=lambda: recorder.verdict is not None,
                        progress=progress)
    except SensorError as exc:
        k = recorder.ticks  # the tick whose reading failed
        raise sensor_failure(exc, sensor, k, k * h) from exc
    n = loop.ticks
    rec = {key: v[:n] for key, v in recorder.rec.items()}
    sat = recorder.saturated[:n]
    verdict = recorder.verdict
    counters: dict[str, int] = {}
    ctr_counters = getattr(controller, "counters", None)
    if ctr_counters is not None:
        counters.update({k: int(v) for k, v in vars(ctr_counters).items()})
    slave_counters = getattr(slave, "counters", None)
    if slave_counters is not None:
        counters.update({k: int(v) for k, v in vars(slave_counters).items()})
    msg = (
        f"{n} ticks at {1.0 / h:g} Hz; saturated {int(sat.sum())} ticks; "
        f"final |p - q| = {np.linalg.norm(rec['p'][-1] - rec['q'][-1]):.3g} m"
    )
    if verdict is not None:
        msg = f"stopped, {verdict.describe()}; {msg}"
    snaps = recorder.snapshots
    return CtrSimulationResult(
        loop.t_s, rec["p"], rec["q"], rec["qm"], rec["th"], rec["thd"], rec["qd"], rec["fs"],
        rec["fe"], sat, np.asarray(recorder.snapshot_times, dtype=np.float64),
        np.asarray(snaps) if snaps else np.zeros((0, 0, 3)), counters, msg,
        verdict if verdict is not None else RunHealth("ok"),
    )
