"""Health of a spatial teleoperation run: divergence and sustained oscillation (limit cycles).

Written once for both CTR systems: the tube pair (joints ``[θ1, θ2, l]``, rotations θ1,
θ2) and the N-tube robot of ``ctr5`` (joints ``alpha_1 … alpha_n`` (rad), then the
translation groups ``beta_*`` (m): ``TubeRobot.joint_names``, rotations the first
``TubeRobot.n_tubes``). A closed loop that oscillates stays bounded, so the bound checks
of the simulation loop never fire: with ``Kc1 = diag(100, 100, 80)`` N/m the tube-pair
fig11 step ends in a limit cycle 27 mm from the master with θ1 jumping about 1 rad per
tick. :class:`HealthMonitor` is fed the ground truth of every tick (master ``p``, true
tip ``q``, joints ``θ``) and reports, at the first tick where it happens:

``diverging``
    * a rotation joint moved more than ``max_angle_step`` (default π rad: half a turn)
      in one controller period. Beyond π per sample a sampled loop cannot tell the
      direction of rotation, so no controller can be said to be tracking; or
    * over the last window (``window_s``) the master was at rest, the tip was moving
      (faster than ``rest_tip_speed``) and the tracking error ``|p − q|`` more than
      doubled: the tip is running away from a resting master.
``oscillating``
    Over the last window the master was at rest, the tip (or the rotation joints) kept
    moving faster than the rest speed (in the window's second half, with no more than a
    halving of the path from the first half to the second), and its path length was more than
    ``wander_ratio`` times its net displacement: it goes back and forth (a limit cycle,
    or sensor noise amplified into jitter) instead of settling.

The joint path is that of the rotation joint that moved most in each tick; the
translation joints are not watched directly (their motion moves the tip, which is).

What is *not* checked: the window tests need the master at rest (it moved less than
``rest_tip_speed`` over the window), so an oscillation while the master is moving is
only caught by the per-tick bound. A slow stable loop whose tip moves faster than the
rest speed with a wandering path (tip path ≥ 3× its net displacement within 0.1 s)
would be flagged; the Figs. 11-12 run is not (its tip moves 4.7 m/s on the step tick,
below 0.05 m/s from the third tick on and about 0.01 m/s in its slow phase, on a path
that does not turn back; tested). Thresholds are parameters (:class:`HealthLimits`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from flexteleop._validation import check_positive
from flexteleop.errors import ParameterError, SensorError
from flexteleop.spatial.interfaces import Array

__all__ = ["HEALTH_STATUSES", "HealthLimits", "HealthMonitor", "RunHealth", "RunVerdict",
           "sensor_failure"]

#: Values of :attr:`RunHealth.status`.
HEALTH_STATUSES = ("ok", "diverging", "oscillating")


@dataclass(frozen=True)
class RunHealth:
    """Verdict on a run.

    Parameters
    ----------
    status : {"ok", "diverging", "oscillating"}
        See :mod:`flexteleop.spatial.health`.
    tick : int or None
        Controller tick (0-based) at which the problem was detected; None if ``ok``.
    time_s : float or None
        Simulated time of that tick, s; None if ``ok``.
    detail : str
        What was seen, with the numbers (empty if ``ok``).
    """

    status: str
    tick: int | None = None
    time_s: float | None = None
    detail: str = ""

    @property
    def ok(self) -> bool:
        """True if nothing was detected."""
        return self.status == "ok"

    def describe(self) -> str:
        """One line: ``"<status> at tick k (t = … s): <detail>"`` (or ``"ok"``)."""
        if self.ok:
            return "ok"
        return f"{self.status} at tick {self.tick} (t = {self.time_s:.6g} s): {self.detail}"


@dataclass(frozen=True)
class HealthLimits:
    """Thresholds of :class:`HealthMonitor`.

    Parameters
    ----------
    window_s : float
        Length of the sliding window of the rest tests, s (at least 10 ticks are used).
    rest_tip_speed : float
        Mean tip (and master) speed over a window below which the tip (master) counts
        as at rest, m/s. Default 0.05 m/s: about 4× the slow phase of Fig. 11.
    rest_joint_speed : float
        The same for the rotation joints (θ1, θ2 of the tube pair; ``alpha_*`` of the
        N-tube robot): a rotation of the whole robot about its axis with the tip on the
        axis moves no tip, rad/s.
    max_angle_step : float
        Largest accepted change of a rotation joint in one tick, rad.
    wander_ratio : float
        A window whose tip path is longer than this times its net displacement counts
        as an oscillation (dimensionless, > 1).
    decay : float
        Motion counts as sustained only if the path of the second half of the window is
        at least this fraction of the first half's (dimensionless, in (0, 1]): a
        transient that dies out faster is healthy.
    """

    window_s: float = 0.1
    rest_tip_speed: float = 0.05
    rest_joint_speed: float = 5.0
    max_angle_step: float = math.pi
    wander_ratio: float = 3.0
    decay: float = 0.5

    def __post_init__(self) -> None:
        for name in ("window_s", "rest_tip_speed", "rest_joint_speed", "max_angle_step"):
            check_positive(name, getattr(self, name))
        if not (math.isfinite(self.wander_ratio) and self.wander_ratio > 1.0):
            raise ParameterError("wander_ratio", f"must be > 1, got {self.wander_ratio}")
        if not 0.0 < self.decay <= 1.0:
            raise ParameterError("decay", f"must be in (0, 1], got {self.decay}")


class HealthMonitor:
    """Watches a run tick by tick (see :mod:`flexteleop.spatial.health`).

    Parameters
    ----------
    rate_hz : float
        Controller rate, Hz.
    n_ticks : int
        Number of ticks of the run (the histories are preallocated).
    limits : HealthLimits, optional
        Thresholds.
    position_noise : float
        The sensor's position noise, m (only quoted in the message, as a possible cause).
    n_joints : int
        Number of joints J (default 3: the tube pair's ``[θ1, θ2, l]``).
    rotations : int or sequence of int
        The rotation joints (rad): a count ``r`` (the first ``r`` joints) or their
        0-based indices. Default 2 (θ1, θ2 of the tube pair); for a
        :class:`~flexteleop.mechanics.tubes.torsional.TubeRobot` its ``n_tubes``.
    rotation_names : sequence of str, optional
        Names of the rotation joints in the messages (default ``θ<i+1>`` for index
        ``i``: θ1, θ2 for the tube pair).

    Raises
    ------
    ParameterError
        ``n_joints`` < 1, a rotation index outside ``[0, J)`` or repeated, or
        ``rotation_names`` not one per rotation joint.

    Examples
    --------
    Tube pair (3 joints, θ1 and θ2 rotations):

    >>> mon = HealthMonitor(1000.0, 3)
    >>> mon.update(0, 0.0, np.zeros(3), np.zeros(3), np.zeros(3)) is None
    True
    >>> mon.update(1, 1e-3, np.zeros(3), np.zeros(3), np.array([4.0, 0.0, 0.0])).status
    'diverging'

    Five joints, three rotations first (the ``fig5`` robot: ``alpha_1 … alpha_3``,
    ``beta_1``, ``beta_2_3``); a 4 rad jump of ``alpha_3`` in one tick:

    >>> names = ["alpha_1", "alpha_2", "alpha_3"]
    >>> mon = HealthMonitor(1000.0, 3, n_joints=5, rotations=3, rotation_names=names)
    >>> mon.update(0, 0.0, np.zeros(3), np.zeros(3), np.zeros(5)) is None
    True
    >>> v = mon.update(1, 1e-3, np.zeros(3), np.zeros(3), np.array([0, 0, 4.0, 0, 0]))
    >>> v.status, v.tick, v.detail.split(" rad")[0]
    ('diverging', 1, 'alpha_3 changed by 4')

    A 4 cm jump of a translation joint is not a rotation step (the tip, which it moves,
    is watched instead):

    >>> mon.update(2, 2e-3, np.zeros(3), np.zeros(3), np.array([0, 0, 4.0, 0.04, 0])) is None
    True
    """

    def __init__(self, rate_hz: float, n_ticks: int, limits: HealthLimits | None = None,
                 *, position_noise: float = 0.0, n_joints: int = 3,
                 rotations: int | Sequence[int] = 2,
                 rotation_names: Sequence[str] | None = None) -> None:
        self.h = 1.0 / check_positive("rate_hz", rate_hz)
        self.limits = limits if limits is not None else HealthLimits()
        self.window = max(10, int(round(self.limits.window_s / self.h)))
        self.position_noise = float(position_noise)
        nj = int(n_joints)
        if nj < 1:
            raise ParameterError("n_joints", f"must be >= 1, got {n_joints}")
        if isinstance(rotations, int | np.integer):
            if not 0 <= int(rotations) <= nj:
                raise ParameterError("rotations", f"a count must be in [0, {nj}], got {rotations}")
            rot = list(range(int(rotations)))
        else:
            rot = [int(i) for i in rotations]
            if any(not 0 <= i < nj for i in rot) or len(set(rot)) != len(rot):
                raise ParameterError(
                    "rotations", f"must be distinct joint indices in [0, {nj}), got {rot}")
        self.rotations = np.asarray(rot, dtype=np.intp)
        names = ([f"θ{i + 1}" for i in rot] if rotation_names is None
                 else [str(x) for x in rotation_names])
        if len(names) != len(rot):
            raise ParameterError(
                "rotation_names", f"needs one name per rotation joint ({len(rot)}), "
                f"got {len(names)}")
        self.rotation_names = names
        n = max(int(n_ticks), 1)
        self._p = np.zeros((n, 3))
        self._q = np.zeros((n, 3))
        self._th = np.zeros((n, nj))
        # cumulative path lengths: tip, master, rotation joints (the largest per tick)
        self._cq = np.zeros(n)
        self._cp = np.zeros(n)
        self._cth = np.zeros(n)

    def _flag(self, status: str, k: int, t: float, detail: str) -> RunHealth:
        if self.position_noise > 0.0:
            detail += (f"; the sensor's position noise is {self.position_noise:.3g} m, "
                       "which the loop may be amplifying")
        return RunHealth(status, k, float(t), detail)

    def update(self, k: int, t: float, p: Array, q: Array, theta: Array) -> RunHealth | None:
        """Record tick ``k`` (time ``t`` s; master ``p``, tip ``q`` in m, shape (3,);
        joints ``θ``, shape (J,), rad for the rotations, m for the translations); return
        the verdict if the run is unhealthy, else None."""
        self._p[k], self._q[k], self._th[k] = p, q, theta
        if k == 0:
            return None
        lim = self.limits
        rot = self.rotations
        dth = np.abs(self._th[k, rot] - self._th[k - 1, rot])
        i = int(np.argmax(dth)) if dth.size else 0
        step = float(dth[i]) if dth.size else 0.0
        if not step <= lim.max_angle_step:  # a NaN joint step is flagged too
            return self._flag(
                "diverging", k, t,
                f"{self.rotation_names[i]} changed by {dth[i]:.3g} rad in one tick (limit "
                f"{lim.max_angle_step:.3g} rad: beyond half a turn per period a sampled loop "
                "cannot track)")
        self._cq[k] = self._cq[k - 1] + float(np.linalg.norm(self._q[k] - self._q[k - 1]))
        self._cp[k] = self._cp[k - 1] + float(np.linalg.norm(self._p[k] - self._p[k - 1]))
        self._cth[k] = self._cth[k - 1] + step
        w = self.window
        if k < w:
            return None
        j = k - w
        span = w * self.h
        tip_path = self._cq[k] - self._cq[j]
        master_path = self._cp[k] - self._cp[j]
        joint_path = self._cth[k] - self._cth[j]
        rest = lim.rest_tip_speed * span
        if master_path > rest:
            return None  # the master moves: the rest tests do not apply
        # "moving" = faster than the rest speed over the second half of the window, and
        # not decaying (second half >= decay x first half): a dying transient is healthy.
        mid = k - w // 2
        half = (k - mid) * self.h

        def sustained(c: Array, speed: float) -> bool:
            late, early = c[k] - c[mid], c[mid] - c[j]
            return bool(late > speed * half and late >= lim.decay * early)

        tip_moving = sustained(self._cq, lim.rest_tip_speed)
        joints_moving = sustained(self._cth, lim.rest_joint_speed)
        if not (tip_moving or joints_moving):
            return None
        net = float(np.linalg.norm(self._q[k] - self._q[j]))
        net_th = (float(np.max(np.abs(self._th[k, rot] - self._th[j, rot]))) if rot.size
                  else 0.0)
        rot_label = "/".join(self.rotation_names)
        if (tip_moving and tip_path > lim.wander_ratio * net) or (
                joints_moving and joint_path > lim.wander_ratio * net_th):
            return self._flag(
                "oscillating", k, t,
                f"with the master at rest, over the last {span:.3g} s the tip travelled "
                f"{tip_path:.3g} m (mean {tip_path / span:.3g} m/s) for a net displacement of "
                f"{net:.3g} m, and {rot_label} {joint_path:.3g} rad for a net {net_th:.3g} rad: "
                f"the loop is not settling (limit cycle, or amplified noise); |p - q| = "
                f"{np.linalg.norm(self._p[k] - self._q[k]):.3g} m")
        e_k = float(np.linalg.norm(self._p[k] - self._q[k]))
        e_j = float(np.linalg.norm(self._p[j] - self._q[j]))
        if tip_moving and e_k > 2.0 * e_j + rest:
            return self._flag(
                "diverging", k, t,
                f"with the master at rest, the tracking error |p - q| grew from {e_j:.3g} m to "
                f"{e_k:.3g} m over the last {span:.3g} s")
        return None


def sensor_failure(exc: SensorError, sensor: object, tick: int, time_s: float) -> SensorError:
    """``exc`` (a reading the controller refused) re-worded with the tick, the time and
    the sensor's settings, so the message names the likely cause.

    Parameters
    ----------
    exc : SensorError
        The controller's error.
    sensor : ShapeSensor
        The sensor that produced the reading (its ``n_stations``, ``position_noise`` (m)
        and ``rotation_noise`` (rad) are quoted when it has them).
    tick : int
        Controller tick (0-based).
    time_s : float
        s.
    """
    parts = [f"{name} = {getattr(sensor, name):.3g}{unit}"
             for name, unit in (("position_noise", " m"), ("rotation_noise", " rad"))
             if isinstance(getattr(sensor, name, None), int | float)]
    n = getattr(sensor, "n_stations", None)
    if isinstance(n, int):
        parts.append(f"n_stations = {n}")
    settings = f" ({', '.join(parts)})" if parts else ""
    hint = ""
    if float(getattr(sensor, "position_noise", 0.0) or 0.0) > 0.0:
        hint = "; is the sensor's position noise too large for its station spacing?"
    return SensorError(f"tick {tick} (t = {time_s:.6g} s): sensor {type(sensor).__name__}"
                       f"{settings} gave an unusable reading: {exc}{hint}")


class _RunRecord(Protocol):
    # read-only members: the results are frozen dataclasses
    @property
    def health(self) -> RunHealth: ...
    @property
    def master_position_m(self) -> Array: ...
    @property
    def tip_position_m(self) -> Array: ...
    @property
    def t_s(self) -> Array: ...
    @property
    def tip_force_N(self) -> Array: ...


class RunVerdict:
    """What a spatial run's result says of itself, written once for ``ctr`` and ``ctr5``:
    the result dataclass deriving from it has the fields ``health`` (:class:`RunHealth`),
    ``master_position_m`` and ``tip_position_m`` (each (n, 3), m)."""

    @property
    def status(self: _RunRecord) -> str:
        """``"ok"``, ``"diverging"`` or ``"oscillating"`` (:class:`RunHealth`)."""
        return self.health.status

    @property
    def tip_error_m(self: _RunRecord) -> Array:
        """``|p − q|`` per tick, shape (n,), m."""
        return np.asarray(np.linalg.norm(self.master_position_m - self.tip_position_m, axis=1))

    # What a campaign's metrics read of a run (flexteleop.campaigns._metrics.CampaignResult).
    def speed_m_s(self: _RunRecord) -> Array:
        """Tip speed by backward differences, shape (n,), m/s (0 at the first tick)."""
        v = np.linalg.norm(np.diff(self.tip_position_m, axis=0), axis=1) / np.diff(self.t_s)
        return np.concatenate([[0.0], v])

    def tracking_error_m(self: _RunRecord) -> Array:
        """``|p − q|`` per tick, shape (n,), m (:attr:`tip_error_m`)."""
        return np.asarray(np.linalg.norm(self.master_position_m - self.tip_position_m, axis=1))

    def tip_force_norm_N(self: _RunRecord) -> Array:
        """``|fe|`` per tick, shape (n,), N."""
        return np.asarray(np.linalg.norm(self.tip_force_N, axis=1))

    def health_flagged(self: _RunRecord) -> bool:
        """The run-health monitor stopped the run as diverging or oscillating."""
        return not self.health.ok
