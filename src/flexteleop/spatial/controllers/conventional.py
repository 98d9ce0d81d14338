"""The conventional rival of the paper's controller on the two tube models: joint-space
position exchange through the kinematics (paper ref. [8] in 3-D).

The master position is mapped to joint targets by the model's inverse kinematics and
the slave joints are coupled to them by a PD whose stiffness is the master coupling
``Kc1`` mapped to joint space, ``Ks = Jᵀ Kc1 J``, ``Ds = Jᵀ Kc2 J + Kc4`` (``J`` the tip
Jacobian at the measured joints); the master receives, without any ``Jᵀ``,
``fm = −Kc1 (p − FK(θ)) − Kc2 (ṗ − d/dt FK(θ))`` (eq. (19) with the kinematic tip in
place of the measured one; the kernel
:func:`~flexteleop.spatial.controllers._kernels.eq19_backward`).

* :class:`ConventionalCtrController`, the tube pair: ``θd`` the closed-form IK of ``p``
  (eq. (13)), ``Kc3`` unused;
* :class:`Ctr5Conventional`, the N-tube robot: ``θd = θ + J⁺ (p − FK(θ, 0))`` (one
  weighted DLS step), ``Ks = Jᵀ Kc1 J + Kc3`` (``Kc3`` a weak null-space spring).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_vector, check_positive
from flexteleop.core.interfaces import MasterReading
from flexteleop.mechanics.tubes.model import project_joints
from flexteleop.mechanics.tubes.pair import TubePair, tip_position_core
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.controllers._kernels import (
    conventional_law,
    eq19_backward,
    joint_target,
)
from flexteleop.spatial.controllers.base import (
    Ctr5Command,
    Ctr5Counters,
    Ctr5Gains,
    CtrGains,
    PairController,
    TubeRobotController,
    master_position,
)
from flexteleop.spatial.controllers.position_exchange import ik_choice
from flexteleop.spatial.interfaces import Array, CtrCommand, JointCommand, ShapeReading
from flexteleop.spatial.sensor import validate_reading, validate_reading5

__all__ = ["ConventionalCtrController", "Ctr5Conventional"]


class ConventionalCtrController(PairController):
    """Conventional position exchange through the kinematics (paper ref. [8] in 3-D).

    The master position is mapped to joint targets by the closed-form IK,
    ``θd = IK(p)`` (branch closest to the measured joints, saturated if unreachable),
    and the slave joints are coupled to them by a PD whose stiffness is the master
    coupling ``Kc1`` mapped to joint space, ``Ks = Jᵀ Kc1 J`` and
    ``Ds = Jᵀ Kc2 J + Kc4`` (``J`` the eq. (13) Jacobian at the measured joints).
    The master receives, without any Jᵀ,

    ``fm = −Kc1 (p − FK(θ)) − Kc2 (ṗ − d/dt FK(θ))``,

    with ``θ`` the measured joints and ``FK`` eq. (13). To first order this is the
    symmetric joint-space coupling (the force on the master equals minus the force the
    joint PD exerts on the kinematic tip), the 3-D analogue of the 1-DOF conventional
    controller whose stiffness is the series of ``kc1``, the link and the environment.
    ``Kc3`` is unused.

    Parameters
    ----------
    pair : TubePair
        Tube model.
    gains : CtrGains
        ``Kc1``, ``Kc2`` (coupling) and ``Kc4`` (extra joint damping).
    rate_hz : float
        Controller rate, Hz.
    """

    def __init__(
        self, pair: TubePair, gains: CtrGains | None = None, *, rate_hz: float = 1000.0
    ) -> None:
        super().__init__(pair, gains if gains is not None else CtrGains.conventional(), rate_hz)

    def _fk(self, joints: Array) -> Array:
        """FK(θ) of eq. (13), shape (3,), m (compiled, unchecked)."""
        return np.array(tip_position_core(self._P, float(joints[0]), float(joints[1]),
                                          float(joints[2])))

    def _command(self, reading: ShapeReading, p: Array, p_prev: Array | None,
                 fk_prev: Array | None, theta_d_prev: Array | None) -> tuple[CtrCommand, Array]:
        """The command and FK(θ); ``p_prev``/``fk_prev`` None: velocities zero (at rest),
        ``theta_d_prev`` None: ``θ̇d = 0``."""
        theta = np.asarray(reading.joints, dtype=np.float64)
        fk, fm = np.empty(3), np.empty(3)
        ks, ds = np.empty((3, 3)), np.empty((3, 3))
        static = p_prev is None or fk_prev is None
        conventional_law(self._P, theta, p, p if p_prev is None else p_prev,
                          self._zero3 if fk_prev is None else fk_prev, static, self.dt,
                          self._kc1, self._kc2, self._kc4_vec, fk, fm, ks, ds)
        theta_d, theta_dot_d = np.empty(3), np.empty(3)
        prev = theta if theta_d_prev is None else theta_d_prev
        if joint_target(self._P, p, theta, prev, self.dt, theta_d, theta_dot_d):
            saturated = False
        else:  # unreachable master position: nearest reachable point (slow, rare)
            theta_d, saturated, _ = ik_choice(self.pair, p, theta)
            theta_dot_d = (theta_d - prev) / self.dt
        if theta_d_prev is None:
            theta_dot_d = np.zeros(3)
        cmd = CtrCommand(reading.t, fm, JointCommand(theta_d, theta_dot_d, ks, ds),
                         self._fk(theta_d), saturated, False, False)
        return cmd, fk

    def step(self, reading: ShapeReading, master: MasterReading) -> CtrCommand:
        """One controller tick."""
        validate_reading(reading)
        mem = self._memory(reading, master)
        p = master_position(master)
        fk_prev = mem.fk if mem.fk is not None else self._fk(mem.theta)
        cmd, fk = self._command(reading, p, mem.p, fk_prev, mem.theta_d)
        self.counters.ticks += 1
        self.counters.saturated += int(cmd.saturated)
        mem.p, mem.q = p.copy(), np.array(reading.tip, dtype=np.float64)
        mem.theta = np.array(reading.joints, dtype=np.float64)
        mem.theta_d = cmd.joints.theta_d.copy()
        mem.fk = fk
        return cmd

    def static_command(self, reading: ShapeReading, master_position: ArrayLike) -> CtrCommand:
        """The command at rest (velocities zero), without touching the state."""
        validate_reading(reading)
        p = as_vector("master_position", master_position, 3)
        return self._command(reading, p, None, None, None)[0]


class Ctr5Conventional(TubeRobotController):
    """Joint-space conventional position exchange on the N-tube robot (module docstring).

    Parameters
    ----------
    robot : TubeRobot
        Kinematic model (unloaded).
    gains : Ctr5Gains
        Default :meth:`Ctr5Gains.conventional`.
    rate_hz : float
    damping : float
        DLS damping.
    max_step : float
        Cap of the weighted joint step per tick; a capped step is flagged.
    """

    def __init__(self, robot: TubeRobot, gains: Ctr5Gains | None = None, *,
                 rate_hz: float = 1000.0, damping: float = 1e-4,
                 max_step: float = 0.05) -> None:
        super().__init__(robot, gains if gains is not None else
                         Ctr5Gains.conventional(robot.n_joints, robot.n_tubes), rate_hz)
        self.damping = check_positive("damping", damping)
        self.max_step = check_positive("max_step", max_step)
        self._free = robot.solver()
        self._fk_prev: Array | None = None

    def reset(self, reading: ShapeReading, master: MasterReading, *,
              previous_tip: ArrayLike | None = None) -> None:
        """Initialise the differences (``previous_tip``: :meth:`TubeRobotController.reset`)."""
        super().reset(reading, master, previous_tip=previous_tip)
        self._free.reset()
        self._fk_prev = None
        self.counters = Ctr5Counters()

    def step(self, reading: ShapeReading, master: MasterReading) -> Ctr5Command:
        """One tick."""
        validate_reading5(reading, self.n_joints)
        if self._p_prev is None:
            self.reset(reading, master)
        assert self._p_prev is not None
        h = self.dt
        p = np.asarray(master.position, dtype=np.float64)
        theta = np.asarray(reading.joints, dtype=np.float64)
        c = self.counters
        c.ticks += 1
        fk = self._free.solve(theta[: self.n_tubes], self._beta(theta))
        jac = self._free.position_jacobian()
        fk_prev = fk if self._fk_prev is None else self._fk_prev
        fm = np.empty(3)
        eq19_backward(self._kc1, self._kc2, h, p, self._p_prev, fk, fk_prev, fm)
        self._p_prev, self._fk_prev = p.copy(), fk.copy()
        dq, _ = self._dls(jac, p - fk, self.damping)
        step = float(np.max(np.abs(dq / self._w)))
        saturated = step > self.max_step
        if saturated:
            dq *= self.max_step / step
        theta_d, moved = project_joints(self.robot, theta + dq)
        saturated = saturated or moved
        c.saturated += int(saturated)
        ks = jac.T @ (self._kc1[:, None] * jac) + self._kc3_mat
        ds = jac.T @ (self._kc2[:, None] * jac) + self._kc4_mat
        cmd = JointCommand(theta_d, self._zero_j, ks, ds)
        return Ctr5Command(reading.t, fm, cmd, fk + jac @ (theta_d - theta), saturated,
                           False, False)
