"""The fixed-rate simulation loop of the CTR teleoperator.

Per controller tick of length ``h = 1/rate``: the sensor reads the slave, the master
reports its position, the controller computes its command, the master receives the
force and the slave's joint drives are integrated exactly over ``h`` with the command
held, after which the slave's backbone is re-solved under the tissue force.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexteleop._validation import check_allocation, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.ctr.interfaces import Array, CtrController, Master, ShapeSensor
from flexteleop.ctr.plant import CtrSlave
from flexteleop.errors import SimulationDivergedError
from flexteleop.files import write_csv, write_npz

__all__ = ["CtrSimulationResult", "settling_time", "simulate_ctr_teleop"]


@short_repr
@dataclass(frozen=True)
class CtrSimulationResult:
    """Time series of a CTR teleoperation run (time first).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Controller tick times, s.
    master_position : ndarray, shape (n, 3)
        ``p``, m.
    tip_position : ndarray, shape (n, 3)
        True tip ``q``, m.
    measured_tip : ndarray, shape (n, 3)
        Tip as the sensor reported it, m.
    joints : ndarray, shape (n, 3)
        ``[θ1, θ2, l]``, rad, rad, m.
    theta_d : ndarray, shape (n, 3)
        Joint targets, rad, rad, m.
    q_desired : ndarray, shape (n, 3)
        ``qd``, m.
    master_force : ndarray, shape (n, 3)
        Force on the master (``fs``), N.
    tip_force : ndarray, shape (n, 3)
        Force of the tissue on the tip ``fe``, N.
    saturated : ndarray of bool, shape (n,)
        Tick where ``qd`` (or ``p``) was outside the workspace and was saturated.
    snapshot_times : ndarray, shape (k,)
        s.
    snapshots : ndarray, shape (k, n_nodes, 3)
        True backbone positions at ``snapshot_times``, m.
    counters : dict
        Controller and plant event counts (ticks, saturated, model_force_clipped,
        rod_failures, contact_solves, hard_stops).
    message : str
        Summary of the run.
    """

    t: Array
    master_position: Array
    tip_position: Array
    measured_tip: Array
    joints: Array
    theta_d: Array
    q_desired: Array
    master_force: Array
    tip_force: Array
    saturated: Array
    snapshot_times: Array
    snapshots: Array
    counters: dict[str, int]
    message: str

    @property
    def tip_error(self) -> Array:
        """``|p − q|`` per tick, shape (n,), m."""
        return np.linalg.norm(self.master_position - self.tip_position, axis=1)

    def to_columns(self) -> dict[str, Array]:
        """The run as unit-suffixed columns, each shape (n,).

        First the paper's Fig. 11 columns ``t_s, p_x_m … q_z_m, theta1_rad, theta2_rad,
        l_m``, then the measured tip ``qm``, desired tip ``qd`` (m), master force ``fs``
        and tissue force on the tip ``fe`` (N), the joint targets and the saturation flag.
        """
        cols: dict[str, Array] = {"t_s": self.t}
        for sym, arr in (("p", self.master_position), ("q", self.tip_position)):
            for i, ax in enumerate("xyz"):
                cols[f"{sym}_{ax}_m"] = arr[:, i]
        cols.update(theta1_rad=self.joints[:, 0], theta2_rad=self.joints[:, 1],
                    l_m=self.joints[:, 2])
        for sym, arr, unit in (("qm", self.measured_tip, "m"), ("qd", self.q_desired, "m"),
                               ("fs", self.master_force, "N"), ("fe", self.tip_force, "N")):
            for i, ax in enumerate("xyz"):
                cols[f"{sym}_{ax}_{unit}"] = arr[:, i]
        cols.update(theta1_d_rad=self.theta_d[:, 0], theta2_d_rad=self.theta_d[:, 1],
                    l_d_m=self.theta_d[:, 2])
        cols["saturated_bool"] = self.saturated.astype(np.float64)
        return cols

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` to a CSV file atomically."""
        return write_csv(path, self.to_columns())

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` and the backbone snapshots (``snapshots_m``, shape
        (k, n_nodes, 3), at ``snapshot_times_s``) to a compressed NPZ atomically."""
        return write_npz(path, {**self.to_columns(), "snapshot_times_s": self.snapshot_times,
                                "snapshots_m": self.snapshots})


def settling_time(t: Array, x: Array, target: float, band: float) -> float:
    """First time after which ``|x − target| <= band`` holds to the end, s.

    Returns ``inf`` if the signal is outside the band at the last sample.

    Examples
    --------
    >>> t = np.linspace(0, 1, 11)
    >>> round(settling_time(t, np.exp(-10 * t), 0.0, 0.05), 12)
    0.3
    """
    err = np.abs(np.asarray(x) - target) > band
    if err[-1]:
        return float("inf")
    idx = np.nonzero(err)[0]
    return float(t[0] if idx.size == 0 else t[idx[-1] + 1])


def simulate_ctr_teleop(
    slave: CtrSlave,
    sensor: ShapeSensor,
    master: Master,
    controller: CtrController,
    duration: float,
    *,
    snapshot_times: Sequence[float] = (),
    divergence_bound: float = 1.0,
    progress: Callable[[int, int], None] | None = None,
) -> CtrSimulationResult:
    """Run the teleoperator for ``duration`` seconds at the controller's rate.

    Parameters
    ----------
    slave : CtrSlave
        Plant (its ``state()`` is recorded; the controller never sees it).
    sensor : ShapeSensor
        Shape sensor + encoders.
    master : Master
        Master device (position source or dynamic).
    controller : CtrController
        Controller; ``controller.rate_hz`` sets the tick.
    duration : float
        s.
    snapshot_times : sequence of float
        Times (s) at which to store the true backbone (nearest tick).
    divergence_bound : float
        Raise :class:`SimulationDivergedError` if the tip leaves a ball of this radius
        (m) around the base, or the master force exceeds ``1e3 × divergence_bound`` N.
    progress : callable, optional
        ``progress(done, total)`` called every 50 ticks.

    Raises
    ------
    SimulationDivergedError
        Non-finite or unbounded state, with the time.
    SensorError, ConvergenceError
        From the controller (see its documentation).
    """
    duration = check_positive("duration", duration)
    h = 1.0 / check_positive("rate_hz", controller.rate_hz)
    check_allocation("duration", duration / h + 1, 25, hint="shorten the duration")
    n = int(round(duration / h)) + 1
    snap_idx = {min(n - 1, max(0, int(round(ts / h)))): ts for ts in snapshot_times}
    rec = {k: np.zeros((n, 3)) for k in ("p", "q", "qm", "th", "thd", "qd", "fs", "fe")}
    sat = np.zeros(n, dtype=bool)
    snaps_t: list[float] = []
    snaps: list[Array] = []
    reading = sensor.read(slave)
    controller.reset(reading, master.read())
    t: Array = np.arange(n, dtype=np.float64) * h
    for k in range(n):
        if k > 0:
            reading = sensor.read(slave)
        mr = master.read()
        cmd = controller.step(reading, mr)
        st = slave.state()
        rec["p"][k], rec["q"][k], rec["qm"][k] = mr.position, st.tip, reading.tip
        rec["th"][k], rec["thd"][k], rec["qd"][k] = st.joints, cmd.joints.theta_d, cmd.q_desired
        rec["fs"][k], rec["fe"][k] = cmd.master_force, st.tip_force
        sat[k] = cmd.saturated
        if k in snap_idx:
            snaps_t.append(float(t[k]))
            snaps.append(slave.backbone().positions.copy())
        finite = all(np.all(np.isfinite(rec[key][k])) for key in rec)
        if not finite:
            raise SimulationDivergedError("non-finite signal in the CTR teleoperator", t[k])
        if np.linalg.norm(st.tip) > divergence_bound or (
            np.linalg.norm(cmd.master_force) > 1e3 * divergence_bound
        ):
            raise SimulationDivergedError(
                f"CTR teleoperator left its bounded region (|q| = {np.linalg.norm(st.tip):.3g} m,"
                f" |fs| = {np.linalg.norm(cmd.master_force):.3g} N)",
                t[k],
            )
        if k < n - 1:
            master.advance(cmd.master_force, h)
            slave.advance(cmd.joints, h)
        if progress is not None and (k % 50 == 0 or k == n - 1):
            progress(k + 1, n)
    counters: dict[str, int] = {}
    ctr_counters = getattr(controller, "counters", None)
    if ctr_counters is not None:
        counters.update({k: int(v) for k, v in vars(ctr_counters).items()})
    counters.update({k: int(v) for k, v in vars(slave.counters).items()})
    msg = (
        f"{n} ticks at {1.0 / h:g} Hz; saturated {int(sat.sum())} ticks; "
        f"final |p - q| = {np.linalg.norm(rec['p'][-1] - rec['q'][-1]):.3g} m"
    )
    return CtrSimulationResult(
        t, rec["p"], rec["q"], rec["qm"], rec["th"], rec["thd"], rec["qd"], rec["fs"],
        rec["fe"], sat, np.asarray(snaps_t, dtype=np.float64),
        np.asarray(snaps) if snaps else np.zeros((0, 0, 3)), counters, msg,
    )
