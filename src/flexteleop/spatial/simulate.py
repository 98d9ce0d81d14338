"""One simulation loop for every spatial teleoperator (the tube pair and the N-tube robot).

:func:`run_spatial` runs :func:`flexteleop.runtime.run_loop` on a
:class:`~flexteleop.runtime.clock.SimulatedClock`. Per controller tick of length
``h = 1/rate``: the sensor reads the slave, the master reports its position, the
controller computes its command, the master receives the force and the slave holds the
joint command over ``h``. :class:`SpatialRecorder` stores each tick in preallocated
arrays (J joints; it needs only the :class:`~flexteleop.spatial.interfaces.Slave`
Protocol, plus ``tip_force()`` when the slave has it), guards against divergence and
feeds the run-health monitor (:mod:`flexteleop.spatial.health`), which stops a diverging
or oscillating run at the tick it is detected. Each system wraps the :class:`SpatialRun`
in its own result record (``flexteleop.ctr.simulate``, ``flexteleop.ctr5.simulate``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flexteleop._validation import as_finite_array, check_allocation, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.errors import SensorError, SimulationDivergedError
from flexteleop.runtime.clock import ClockStamped, SimulatedClock
from flexteleop.runtime.loop import run_loop
from flexteleop.spatial.health import HealthLimits, HealthMonitor, RunHealth, sensor_failure
from flexteleop.spatial.interfaces import Array, Master, ShapeReading, ShapeSensor, Slave

__all__ = ["SpatialRecorder", "SpatialRun", "run_spatial"]


class SpatialRecorder:
    """Preallocated per-tick recorder (a loop Recorder) with a divergence guard.

    Parameters
    ----------
    n_ticks : int
        Rows to allocate.
    n_joints : int
        Joints J of the slave.
    divergence_bound : float
        Raise :class:`SimulationDivergedError` if the true tip leaves a ball of this
        radius (m) around the base, the master force exceeds ``1e3 × divergence_bound``
        N, or a recorded signal is not finite.
    monitor : HealthMonitor, optional
        Fed the ground truth of every tick (master ``p``, true tip ``q``, joints); its
        first verdict is kept in ``verdict`` (None while healthy).
    snapshot_ticks : mapping of int to float, optional
        Tick index -> requested time (s) at which to store the true backbone.
    label : str
        Names the teleoperator in the divergence messages.

    Attributes
    ----------
    v3 : dict of (n_ticks, 3) arrays
        ``p``, ``q``, ``qm``, ``qd`` (m), ``fs``, ``fe`` (N).
    th, thd : (n_ticks, J) arrays
        Joints and joint targets (rad, m).
    sat, lim : (n_ticks,) bool
        ``saturated`` and ``unstable_limited`` of the commands.
    margin : (n_ticks,) float
        The command's ``stability_margin`` (nan when it has none).
    """

    def __init__(self, n_ticks: int, n_joints: int = 3, divergence_bound: float = 1.0,
                 monitor: HealthMonitor | None = None, *,
                 snapshot_ticks: dict[int, float] | None = None,
                 label: str = "spatial teleoperator") -> None:
        self.monitor = monitor
        self.verdict: RunHealth | None = None
        self.ticks = 0
        self.v3 = {k: np.zeros((n_ticks, 3)) for k in ("p", "q", "qm", "qd", "fs", "fe")}
        self.th = np.zeros((n_ticks, n_joints))
        self.thd = np.zeros((n_ticks, n_joints))
        self.sat = np.zeros(n_ticks, dtype=bool)
        self.lim = np.zeros(n_ticks, dtype=bool)
        self.margin = np.full(n_ticks, np.nan)
        self.bound = check_positive("divergence_bound", divergence_bound)
        self.snapshot_ticks = dict(snapshot_ticks or {})
        self.snapshot_times: list[float] = []
        self.snapshots: list[Array] = []
        self.label = label

    def record(self, k: int, t: float, master: MasterReading, reading: ShapeReading,
               command: Any, plant: Slave) -> None:
        """Row ``k``; checks that the run stays finite and bounded."""
        v = self.v3
        bb = plant.backbone()
        v["p"][k] = master.position
        v["q"][k] = bb.positions[-1]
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
        if k in self.snapshot_ticks:
            self.snapshot_times.append(float(t))
            self.snapshots.append(np.array(bb.positions, dtype=np.float64))
        if not (all(np.all(np.isfinite(a[k])) for a in v.values())
                and np.all(np.isfinite(self.th[k])) and np.all(np.isfinite(self.thd[k]))):
            raise SimulationDivergedError(f"non-finite signal in the {self.label}", t)
        qn = float(np.linalg.norm(v["q"][k]))
        fn = float(np.linalg.norm(v["fs"][k]))
        if qn > self.bound or fn > 1e3 * self.bound:
            raise SimulationDivergedError(
                f"{self.label} left its bounded region (|q| = {qn:.3g} m, "
                f"|fs| = {fn:.3g} N)", t)
        self.ticks = k + 1
        if self.monitor is not None and self.verdict is None:
            self.verdict = self.monitor.update(k, t, v["p"][k], v["q"][k], self.th[k])


@short_repr
@dataclass(frozen=True, eq=False)
class SpatialRun:
    """What :func:`run_spatial` recorded, trimmed to the ticks run (time first).

    ``v3``, ``th``, ``thd``, ``sat``, ``lim``, ``margin`` as :class:`SpatialRecorder`;
    ``t_s`` (n,) s; backbone snapshots (k, n_nodes, 3) m at ``snapshot_times_s``;
    ``counters`` of the controller and the slave; ``message``; ``health``.
    """

    t_s: Array
    v3: dict[str, Array]
    th: Array
    thd: Array
    sat: Array
    lim: Array
    margin: Array
    snapshot_times_s: Array
    snapshots_m: Array
    counters: dict[str, int]
    message: str
    health: RunHealth = field(default_factory=lambda: RunHealth("ok"))


def _counters(*parts: object) -> dict[str, int]:
    """The ``counters`` of each part (controller, slave) as one dict of ints."""
    out: dict[str, int] = {}
    for part in parts:
        cnt = getattr(part, "counters", None)
        if cnt is not None:
            out.update({k: int(val) for k, val in vars(cnt).items()})
    return out


def check_run_size(duration_s: float, rate_hz: float, floats_per_tick: int,
                   hint: str = "shorten the duration") -> float:
    """The checks :func:`run_spatial` makes of a run's length before it builds anything
    (a campaign asks them of every case at load); returns the period, s.

    Raises
    ------
    ParameterError
        ``duration_s`` (s) or ``rate_hz`` (Hz) not positive, or the run's ticks
        (``floats_per_tick`` recorded values each) would not fit in memory
        (:func:`~flexteleop._validation.check_allocation`).
    """
    duration_s = check_positive("duration_s", duration_s)
    h = 1.0 / check_positive("rate_hz", rate_hz)
    check_allocation("duration_s", duration_s / h + 1, floats_per_tick, hint=hint)
    return h


def run_spatial(slave: Slave, sensor: ShapeSensor, master: Master, controller: Any,
                duration_s: float, *, floats_per_tick: int, label: str,
                snapshot_times_s: Sequence[float] = (), divergence_bound: float = 1.0,
                progress: Progress | None = None, health: HealthLimits | None = None,
                monitor_options: dict[str, Any] | None = None,
                allocation_hint: str = "shorten the duration",
                reword_sensor_errors: bool = True) -> SpatialRun:
    """Run a spatial teleoperator for ``duration_s`` s at ``controller.rate_hz``.

    Parameters
    ----------
    slave, sensor, master, controller
        The loop parts (the controller has ``rate_hz``, ``reset`` and ``step``).
    duration_s : float
        Run length, s.
    floats_per_tick : int
        Recorded values per tick, for the memory check.
    label : str
        Names the teleoperator in the divergence messages.
    snapshot_times_s : sequence of float
        Times (s) at which to store the true backbone (nearest tick).
    divergence_bound : float
        See :class:`SpatialRecorder`.
    progress : Progress, optional
        ``progress(fraction)``.
    health : HealthLimits, optional
        Thresholds of the :class:`~flexteleop.spatial.health.HealthMonitor`.
    monitor_options : dict, optional
        Extra keywords of the monitor (``n_joints``, ``rotations``, ``rotation_names``).
    allocation_hint : str
        Hint of the memory-check error.
    reword_sensor_errors : bool
        Re-raise a controller's :class:`SensorError` with the tick, the time and the
        sensor's settings (:func:`~flexteleop.spatial.health.sensor_failure`).

    Raises
    ------
    ParameterError
        ``duration_s``, the rate or ``divergence_bound`` not > 0, a snapshot time not
        finite, or the run would not fit in memory.
    SimulationDivergedError
        Non-finite or unbounded state, with the time.
    """
    h = check_run_size(duration_s, controller.rate_hz, floats_per_tick, allocation_hint)
    n = int(round(duration_s / h)) + 1
    check_positive("divergence_bound", divergence_bound)
    snap_times = as_finite_array("snapshot_times_s", list(snapshot_times_s), (None,))
    snap_idx = {min(n - 1, max(0, int(round(ts / h)))): float(ts) for ts in snap_times}
    nj = int(np.asarray(slave.joint_positions()).size)
    monitor = HealthMonitor(1.0 / h, n, health,
                            position_noise=float(getattr(sensor, "position_noise", 0.0)),
                            **(monitor_options or {}))
    rec = SpatialRecorder(n, nj, divergence_bound, monitor, snapshot_ticks=snap_idx,
                          label=label)
    clock = SimulatedClock(h)
    try:
        loop = run_loop(master=ClockStamped(master, clock), sensor=ClockStamped(sensor, clock),
                        plant=slave, controller=controller, clock=clock, n_ticks=n,
                        recorder=rec, should_stop=lambda: rec.verdict is not None,
                        progress=progress)
    except SensorError as exc:
        if not reword_sensor_errors:
            raise
        k = rec.ticks  # the tick whose reading failed
        raise sensor_failure(exc, sensor, k, k * h) from exc
    n = loop.ticks
    v = {key: a[:n] for key, a in rec.v3.items()}
    sat = rec.sat[:n]
    msg = (f"{n} ticks at {1.0 / h:g} Hz; saturated {int(sat.sum())} ticks; "
           f"final |p - q| = {np.linalg.norm(v['p'][-1] - v['q'][-1]):.3g} m")
    verdict = rec.verdict
    if verdict is not None:
        msg = f"stopped, {verdict.describe()}; {msg}"
    snaps = rec.snapshots
    return SpatialRun(loop.t_s, v, rec.th[:n], rec.thd[:n], sat, rec.lim[:n], rec.margin[:n],
                      np.asarray(rec.snapshot_times, dtype=np.float64),
                      np.asarray(snaps) if snaps else np.zeros((0, 0, 3)),
                      _counters(controller, slave), msg,
                      verdict if verdict is not None else RunHealth("ok"))
