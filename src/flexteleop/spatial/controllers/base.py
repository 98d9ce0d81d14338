"""What every spatial controller shares: gains, event counters, the command and a base.

One gains record (:class:`SpatialGains`: ``Kc1``, ``Kc2`` of eq. (19) on the 3-D tip,
``Kc3``, ``Kc4`` of the joint PD on the J joints) with the defaults of each shipped robot
(:class:`CtrGains` for the tube pair, :class:`Ctr5Gains` for the N-tube robot), one set
of counters, and :class:`SpatialController`: the rate, the gain arrays the kernels take,
and eq. (19)'s master force, written once (:func:`~flexteleop.spatial.controllers._kernels.eq19`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar, Self, cast

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_gain_vector, as_vector, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.core.reprs import short_repr
from flexteleop.errors import ParameterError
from flexteleop.mechanics.tubes.model import joint_limits
from flexteleop.mechanics.tubes.pair import TubePair
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.controllers._kernels import eq19
from flexteleop.spatial.interfaces import Array, CtrCommand, ShapeReading
from flexteleop.spatial.sensor import validate_reading, validate_reading5

__all__ = ["ControllerCounters", "Ctr5Command", "Ctr5Counters", "Ctr5Gains", "CtrGains",
           "PairController", "SpatialController", "SpatialGains", "TickCounters",
           "TubeRobotController", "master_position"]


@short_repr
@dataclass(frozen=True)
class SpatialGains:
    """Diagonal gains of a spatial position-exchange controller (SI units).

    Parameters
    ----------
    kc1 : array_like, shape (3,) or scalar
        ``Kc1`` of eq. (19), N/m (base x, y, z).
    kc2 : array_like, shape (3,) or scalar
        ``Kc2`` of eq. (19), N·s/m (may be 0).
    kc3 : array_like, shape (J,)
        Joint PD stiffness: N·m/rad for rotations, N/m for translations.
    kc4 : array_like, shape (J,) or scalar
        Joint PD damping: N·m·s/rad, N·s/m (> 0).

    Notes
    -----
    ``J`` is :attr:`n_joints` when a subclass fixes it (the tube pair: 3), else the
    length of ``kc3``. The paper gives no values for the CTR (Sec. IV-E); the defaults
    of the subclasses are the ones chosen in ``docs/ctr-teleop.md``.
    """

    kc1: ArrayLike = (8.0, 8.0, 80.0)
    kc2: ArrayLike = (1e-3, 1e-3, 1e-3)
    kc3: ArrayLike = (1e3, 1e3, 1e6)
    kc4: ArrayLike = (5.0, 5.0, 5e3)

    #: Joint count the gains are for (None: the length of ``kc3``).
    n_joints: ClassVar[int | None] = None

    def __post_init__(self) -> None:
        n = self.n_joints
        if n is None:
            n = int(np.atleast_1d(np.asarray(self.kc3, dtype=np.float64)).size)
        object.__setattr__(self, "kc1", as_gain_vector("kc1", self.kc1, 3, positive=True))
        object.__setattr__(self, "kc2", as_gain_vector("kc2", self.kc2, 3, positive=False))
        object.__setattr__(self, "kc3", as_gain_vector("kc3", self.kc3, n, positive=True))
        object.__setattr__(self, "kc4", as_gain_vector("kc4", self.kc4, n, positive=True))

    @property
    def size(self) -> int:
        """Number of joints J the joint gains ``kc3``, ``kc4`` are for."""
        return int(np.asarray(self.kc3).size)

    def with_kc1(self, kc1: ArrayLike) -> Self:
        """The same gains with another ``Kc1`` (N/m)."""
        return replace(self, kc1=kc1)

    def scaled_kc1(self, scale: float) -> Self:
        """The same gains with ``Kc1`` multiplied by ``scale`` (a stability sweep's axis)."""
        return self.with_kc1(float(scale) * np.asarray(self.kc1, dtype=np.float64))

    def as_dict(self) -> dict[str, list[float]]:
        """Gains as plain lists (for JSON summaries)."""
        return {k: [float(x) for x in np.asarray(getattr(self, k))]
                for k in ("kc1", "kc2", "kc3", "kc4")}


@short_repr
@dataclass(frozen=True)
class CtrGains(SpatialGains):
    """Gains of the tube-pair controllers (joints ``[θ1, θ2, l]``; :class:`SpatialGains`)."""

    n_joints: ClassVar[int | None] = 3

    @classmethod
    def paper_sec4e(cls) -> CtrGains:
        """Gains used for Figs. 11-12 (chosen here; the paper gives none)."""
        return cls()

    @classmethod
    def conventional(cls) -> CtrGains:
        """Gains for the conventional rival: same ``Kc1``; ``Kc2 = 5 ms · Kc1`` so the
        coupling has a 5 ms time constant; small joint damping ``Kc4``."""
        return cls(kc1=(8.0, 8.0, 80.0), kc2=(0.04, 0.04, 0.4), kc3=(1e3, 1e3, 1e6),
                   kc4=(1e-6, 1e-6, 1e-3))


@short_repr
@dataclass(frozen=True)
class Ctr5Gains(SpatialGains):
    """Gains of the N-tube controllers (J joints from ``kc3``; :class:`SpatialGains`)."""

    kc3: ArrayLike = (1e3, 1e3, 1e3, 1e6, 1e6)
    kc4: ArrayLike = (5.0, 5.0, 5.0, 5e3, 5e3)

    @classmethod
    def conventional(cls, n_joints: int = 5, n_tubes: int = 3) -> Ctr5Gains:
        """Rival gains: same ``Kc1``; ``Kc2 = 5 ms · Kc1``; ``Kc3`` a weak null-space
        spring, ``Kc4`` small (the coupling sets the joint lag)."""
        k3 = np.full(n_joints, 1e2)
        k3[:n_tubes] = 1e-2
        k4 = np.full(n_joints, 1e-1)
        k4[:n_tubes] = 1e-5
        return cls(kc1=(8.0, 8.0, 80.0), kc2=(0.04, 0.04, 0.4), kc3=k3, kc4=k4)


@dataclass
class TickCounters:
    """Event counters every spatial controller keeps (results carry them)."""

    ticks: int = 0
    saturated: int = 0
    model_force_clipped: int = 0
    rod_failures: int = 0


@dataclass
class ControllerCounters(TickCounters):
    """Counters of the tube-pair controllers: plus the current run of failed rod solves."""

    consecutive_rod_failures: int = 0


@dataclass
class Ctr5Counters(TickCounters):
    """Counters of the N-tube controllers: plus the stability checks and their limits."""

    unstable_limited: int = 0
    stability_checks: int = 0


@short_repr
@dataclass(frozen=True)
class Ctr5Command(CtrCommand):
    """:class:`~flexteleop.spatial.interfaces.CtrCommand` with the N-tube diagnostics.

    Extra fields: ``unstable_limited`` (the target was pulled back because the model
    was unstable there), ``stability_margin`` (last margin computed, 1 at the tip,
    <= 0 unstable; nan before the first check).
    """

    unstable_limited: bool = False
    stability_margin: float = math.nan


_F64 = np.dtype(np.float64)


def master_position(master: MasterReading) -> Array:
    """The master position as a finite float64 (3,) array (ParameterError otherwise).

    A finite float64 (3,) array is used as is (cheap check); anything else goes through
    :func:`as_vector`.
    """
    p = master.position
    if (type(p) is np.ndarray and p.dtype == _F64 and p.shape == (3,)
            and math.isfinite(p[0]) and math.isfinite(p[1]) and math.isfinite(p[2])):
        return p
    return as_vector("master position", p, 3)


def _readonly(a: Array) -> Array:
    a.setflags(write=False)
    return a


class SpatialController:
    """Base of the spatial controllers: gains, rate and eq. (19).

    Parameters
    ----------
    gains : SpatialGains
        With ``n_joints`` joint gains.
    rate_hz : float
        Controller rate, Hz.
    n_joints : int
        Joints of the robot.
    robot_name : str
        Names the robot in the error for gains of the wrong size.

    Attributes
    ----------
    gains, dt (s), counters
    """

    #: Gains class the controller accepts.
    gains_type: ClassVar[type[SpatialGains]] = SpatialGains
    counters: TickCounters

    def __init__(self, gains: SpatialGains, rate_hz: float, n_joints: int, *,
                 robot_name: str = "the robot") -> None:
        if not isinstance(gains, self.gains_type):
            raise ParameterError("gains", f"must be a {self.gains_type.__name__}")
        if gains.size != n_joints:
            raise ParameterError("gains", f"kc3/kc4 need {n_joints} values for "
                                 f"{robot_name}, got {gains.size}")
        self.gains = gains
        self._rate = check_positive("rate_hz", rate_hz)
        self.dt = 1.0 / self._rate
        self._kc1 = np.asarray(gains.kc1, dtype=np.float64)
        self._kc2 = np.asarray(gains.kc2, dtype=np.float64)
        self._kc4_vec = np.asarray(gains.kc4, dtype=np.float64)
        # Joint PD matrices shared by every command (read only).
        self._kc3_mat = _readonly(np.diag(np.asarray(gains.kc3, dtype=np.float64)))
        self._kc4_mat = _readonly(np.diag(np.asarray(gains.kc4, dtype=np.float64)))

    @property
    def rate_hz(self) -> float:
        """Controller rate, Hz."""
        return self._rate

    def master_force(self, p: Array, q: Array, p_dot: Array, q_dot: Array) -> Array:
        """``fs = −Kc1 (p − q) − Kc2 (ṗ − q̇)``, eq. (19), N (positions m, velocities m/s)."""
        out = np.empty(3)
        eq19(self._kc1, self._kc2, np.asarray(p, dtype=np.float64),
             np.asarray(q, dtype=np.float64), np.asarray(p_dot, dtype=np.float64),
             np.asarray(q_dot, dtype=np.float64), out)
        return out


@dataclass
class _Memory:
    p: Array
    q: Array
    theta: Array
    theta_d: Array
    initialised: bool = True
    fk: Array | None = None  # FK(theta), kept by the conventional controller


class PairController(SpatialController):
    """Base of the tube-pair controllers (joints ``[θ1, θ2, l]``; readings checked by
    :func:`~flexteleop.spatial.sensor.validate_reading`)."""

    gains_type: ClassVar[type[SpatialGains]] = CtrGains
    counters: ControllerCounters

    def __init__(self, pair: TubePair, gains: SpatialGains, rate_hz: float) -> None:
        super().__init__(gains, rate_hz, 3)
        self.pair = pair
        self.counters = ControllerCounters()
        self._mem: _Memory | None = None
        self._P = pair.kernel_params
        self._zero3 = np.zeros(3)

    def reset(self, reading: ShapeReading, master: MasterReading) -> None:
        """Initialise the backward differences from a first reading (velocities zero)."""
        validate_reading(reading)
        p = master_position(master)
        self._mem = _Memory(p.copy(), np.array(reading.tip, dtype=np.float64),
                            np.array(reading.joints, dtype=np.float64),
                            np.array(reading.joints, dtype=np.float64))
        self.counters = ControllerCounters()

    def _memory(self, reading: ShapeReading, master: MasterReading) -> _Memory:
        if self._mem is None:
            self.reset(reading, master)
        return cast(_Memory, self._mem)


class TubeRobotController(SpatialController):
    """Base of the N-tube controllers (J robot joints of a
    :class:`~flexteleop.mechanics.tubes.torsional.TubeRobot`; readings checked by
    :func:`~flexteleop.spatial.sensor.validate_reading5`): the IK weighting
    (1 cm ~ 1 rad), the joint limits and the per-tube translations."""

    counters: Ctr5Counters

    def __init__(self, robot: TubeRobot, gains: SpatialGains, rate_hz: float) -> None:
        if not isinstance(robot, TubeRobot):
            raise ParameterError("robot", f"must be a TubeRobot, got {type(robot).__name__}")
        super().__init__(gains, rate_hz, robot.n_joints, robot_name=robot.name or "the robot")
        self.robot = robot
        self.n_joints = robot.n_joints
        self.n_tubes = robot.n_tubes
        self._w = np.ones(self.n_joints)
        self._w[self.n_tubes:] = 0.01          # 1 cm ~ 1 rad (as the tubes IK)
        self._lo, self._hi = joint_limits(robot)
        # index of each tube's translation joint in θ (β_i = θ[_tube_group[i]])
        self._tube_group = np.empty(self.n_tubes, dtype=np.int64)
        for k, grp in enumerate(robot.translation_groups):
            self._tube_group[list(grp)] = self.n_tubes + k
        self.counters = Ctr5Counters()
        self._p_prev: Array | None = None
        self._q_prev: Array | None = None
        self._zero_j = np.zeros(self.n_joints)

    def _beta(self, theta: Array) -> Array:
        """Per-tube β (N,), m, of robot joints ``theta`` (J,) (the solver checks them)."""
        return np.asarray(theta, dtype=np.float64)[self._tube_group]

    def _pinv(self, jac: Array, lam: float) -> Array:
        """Weighted damped pseudo-inverse ``W Jwᵀ (Jw Jwᵀ + λ² I)⁻¹`` (J, 3), ``Jw = J W``."""
        jw = jac * self._w
        a = jw @ jw.T
        a.flat[::4] += lam * lam  # + λ² I (3 x 3)
        return self._w[:, None] * (jw.T @ np.linalg.inv(a))

    def _dls(self, jac: Array, e: Array, lam: float) -> tuple[Array, Array]:
        """Weighted DLS step for task error ``e`` and the null-space projector."""
        pinv = self._pinv(jac, lam)
        return pinv @ e, np.eye(self.n_joints) - pinv @ jac

    def reset(self, reading: ShapeReading, master: MasterReading, *,
              previous_tip: ArrayLike | None = None) -> None:
        """Initialise the backward differences from this reading.

        Parameters
        ----------
        reading, master
            The first readings (velocities zero).
        previous_tip : array_like, shape (3,), optional
            Tip of the tick before, m (default the reading's tip): the first tick's tip
            velocity is then ``(q − previous_tip) / dt`` (a tick-map linearisation).
        """
        validate_reading5(reading, self.n_joints)
        self._p_prev = np.asarray(master.position, dtype=np.float64).copy()
        self._q_prev = (np.asarray(reading.tip, dtype=np.float64).copy()
                        if previous_tip is None
                        else as_vector("previous_tip", previous_tip, 3).copy())
