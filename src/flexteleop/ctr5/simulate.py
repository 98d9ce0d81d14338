"""Simulation of the ctr5 teleoperator through the one fixed-rate loop.

:func:`simulate_ctr5_teleop` runs :func:`flexteleop.runtime.run_loop` on a
:class:`~flexteleop.runtime.clock.SimulatedClock`, as :func:`flexteleop.ctr.simulate_ctr_teleop`
does for the tube pair; :class:`Ctr5Recorder` stores J joints per tick and feeds the
run-health monitor (:mod:`flexteleop.spatial.health`), which stops a diverging or
oscillating run at the tick it is detected.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexteleop._validation import check_allocation, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.errors import SimulationDivergedError
from flexteleop.files import write_csv
from flexteleop.runtime.clock import ClockStamped as _Stamped
from flexteleop.runtime.clock import SimulatedClock
from flexteleop.runtime.loop import run_loop
from flexteleop.spatial.health import HealthLimits, HealthMonitor, RunHealth, RunVerdict
from flexteleop.spatial.interfaces import Array, Master, ShapeReading, ShapeSensor, Slave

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


class Ctr5Recorder:
    """Preallocated per-tick recorder (a loop Recorder) with a divergence guard.

    Parameters
    ----------
    n_ticks : int
    n_joints : int
    divergence_bound : float
        Raise :class:`SimulationDivergedError` if ``|q| > bound`` (m) or
        ``|fs| > 1e3·bound`` (N) or a signal is not finite.
    monitor : HealthMonitor, optional
        Fed the ground truth of every tick (master ``p``, true tip ``q``, joints); its
        first verdict is kept in ``verdict`` (None while healthy).
    """

    def __init__(self, n_ticks: int, n_joints: int, divergence_bound: float = 1.0,
                 monitor: HealthMonitor | None = None) -> None:
        self.monitor = monitor
        self.verdict: RunHealth | None = None
        self.v3 = {k: np.zeros((n_ticks, 3)) for k in ("p", "q", "qm", "qd", "fs", "fe")}
        self.th = np.zeros((n_ticks, n_joints))
        self.thd = np.zeros((n_ticks, n_joints))
        self.sat = np.zeros(n_ticks, dtype=bool)
        self.lim = np.zeros(n_ticks, dtype=bool)
        self.margin = np.full(n_ticks, np.nan)
        self.bound = check_positive("divergence_bound", divergence_bound)

    def record(self, k: int, t: float, master: MasterReading, reading: ShapeReading,
               command: Any, plant: Slave) -> None:
        """Row ``k``."""
        v = self.v3
        v["p"][k] = master.position
        v["q"][k] = plant.backbone().positions[-1]
        v["qm"][k] = reading.tip
        v["qd"][k] = command.q_desired
        v["fs"][k] = command.master_force
        tf = getattr(plant, "tip_force", None)
        v["fe"][k] = tf() if tf is not None else 0.0
        self.th[k] = plant.joint_positions()
        self.thd[k] = command.joints.theta_d
        self.sat[k] = command.saturated
        self.lim[k] = bool(getattr(command, "unstable_limited", False))
        self.margin[k] = float(getattr(command, "stability_margin", np.nan))
        if not (all(np.all(np.isfinite(a[k])) for a in v.values())
                and np.all(np.isfinite(self.th[k]))):
            raise SimulationDivergedError("non-finite signal in the ctr5 teleoperator", t)
        qn = float(np.linalg.norm(v["q"][k]))
        fn = float(np.linalg.norm(v["fs"][k]))
        if qn > self.bound or fn > 1e3 * self.bound:
            raise SimulationDivergedError(
                f"ctr5 teleoperator left its bounded region (|q| = {qn:.3g} m, "
                f"|fs| = {fn:.3g} N)", t)
        if self.monitor is not None and self.verdict is None:
            self.verdict = self.monitor.update(k, t, v["p"][k], v["q"][k], self.th[k])


def check_ctr5_run_size(duration_s: float, rate_hz: float, n_joints: int) -> float:
    """The checks :func:`simulate_ctr5_teleop` makes of its length before it builds
    anything; returns the period, s.

    Raises
    ------
    ParameterError
        ``duration_s`` (s) or ``rate_hz`` (Hz) not positive, or the run's ticks would not
        fit in memory (:func:`~flexteleop._validation.check_allocation`).
    """
    duration_s = check_positive("duration_s", duration_s)
    h = 1.0 / check_positive("rate_hz", rate_hz)
    # recorded per tick: six 3-vectors, joints and targets, flags, margin and time
    check_allocation("duration_s", duration_s / h + 1, 18 + 2 * n_joints + 4,
                     hint="shorten the duration or lower rate_hz")
    return h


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
    h = check_ctr5_run_size(duration_s, controller.rate_hz, nj)
    n = int(round(duration_s / h)) + 1
    robot = getattr(slave, "robot", None)
    names = list(getattr(robot, "joint_names", [f"joint_{j + 1}" for j in range(nj)]))
    n_rot = int(getattr(robot, "n_tubes", max(nj - 1, 0)))
    monitor = HealthMonitor(1.0 / h, n, health,
                            position_noise=float(getattr(sensor, "position_noise", 0.0)),
                            n_joints=nj, rotations=n_rot, rotation_names=names[:n_rot])
    rec = Ctr5Recorder(n, nj, divergence_bound, monitor)
    clock = SimulatedClock(h)
    loop = run_loop(master=_Stamped(master, clock), sensor=_Stamped(sensor, clock),
                    plant=slave, controller=controller, clock=clock, n_ticks=n,
                    recorder=rec, should_stop=lambda: rec.verdict is not None,
                    progress=progress)
    n = loop.ticks
    verdict = rec.verdict
    counters: dict[str, int] = {}
    for part in (controller, slave):
        cnt = getattr(part, "counters", None)
        if cnt is not None:
            counters.update({f"{k}": int(val) for k, val in vars(cnt).items()})
    v = {key: a[:n] for key, a in rec.v3.items()}
    sat = rec.sat[:n]
    err = np.linalg.norm(v["p"][-1] - v["q"][-1])
    msg = (f"{n} ticks at {1.0 / h:g} Hz; saturated {int(sat.sum())} ticks; "
           f"final |p - q| = {err:.3g} m")
    if verdict is not None:
        msg = f"stopped, {verdict.describe()}; {msg}"
    return Ctr5SimulationResult(loop.t_s, v["p"], v["q"], v["qm"], v["qd"], rec.th[:n],
                                rec.thd[:n], v["fs"], v["fe"], sat, rec.lim[:n],
                                rec.margin[:n], names, counters, msg,
                                verdict if verdict is not None else RunHealth("ok"))
