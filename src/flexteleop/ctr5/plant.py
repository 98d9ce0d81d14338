"""The simulated 5-DOF CTR slave: joint drives + torsional N-tube equilibrium under tissue.

Joints ``θ = [α_1 … α_N, β_g1 …]`` (rad, m; the order of
:attr:`TubeRobot.joint_names <flexteleop.mechanics.tubes.torsional.TubeRobot.joint_names>`)
are driven by drives that apply the affine PD law of
:class:`~flexteleop.spatial.interfaces.JointCommand`. Massless joints, as the tube-pair slave
(:mod:`flexteleop.ctr.plant`): ``0 = τ + τ_load`` with
``τ = −Kc3 (θ − θd) − Kc4 (θ̇ − θ̇d)`` (negative feedback, READING-NOTES item 6), i.e.
``θ̇ = θ̇d − Kc4⁻¹ (Kc3 (θ − θd) − τ_load)``, integrated exactly over the tick
(:class:`~flexteleop.spatial.drives.MasslessDrives`, the load held). The load is the
virtual-work map of the tip force through the loaded Jacobian, ``τ_load = J_pᵀ fe``
(Rucker & Webster 2011, eq. (30)).

The backbone is the torsional equilibrium of :mod:`flexteleop.mechanics.tubes.torsional`
(Rucker, Jones & Webster 2010) at the current joints with the tissue force as a dead tip
load; the contact is the conservative tissue force ``F = −∇U`` of
:mod:`flexteleop.spatial.environment` and the 3-D fixed point ``f = F(tip(f))`` is solved by
Newton's method (chord Jacobian ``I − (∂F/∂x) C``) with a warm-started loop solver
(``brentq`` along the normal for an environment without ``force``). The Jacobi
stability test (can the robot snap?) runs every ``stability_every`` ticks; an unstable
equilibrium raises :class:`~flexteleop.errors.SimulationDivergedError` (the plant would
snap: the simulation stops rather than continue on a wrong branch).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from flexteleop._validation import as_vector, check_count, check_positive
from flexteleop.errors import ConvergenceError, ParameterError, SimulationDivergedError
from flexteleop.mechanics.tubes.model import joint_limits, project_joints
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.mechanics.tubes.torsional.solver import TubeLoopSolver
from flexteleop.spatial.drives import MasslessDrives, SlaveStateAccess
from flexteleop.spatial.environment import CtrFreeSpace
from flexteleop.spatial.interfaces import Array, Environment, JointCommand, SlaveBackbone

__all__ = ["Ctr5PlantCounters", "Ctr5Slave", "joint_limits", "loop_backbone", "loop_sensitivity",
           "loop_stability", "project_joints"]


def loop_backbone(loop: TubeLoopSolver) -> SlaveBackbone:
    """Backbone (s, positions, Bishop frames) at the loop solver's last solution, no
    stability test (:meth:`TubeLoopSolver.backbone`)."""
    return SlaveBackbone(*loop.backbone())


def loop_sensitivity(loop: TubeLoopSolver) -> tuple[Array, Array]:
    """Loaded Jacobian in the robot joints (6, J) and compliance (6, 6) at the loop
    solver's last solution (:meth:`TubeLoopSolver.sensitivity`)."""
    return loop.sensitivity()


def loop_stability(loop: TubeLoopSolver) -> tuple[bool, float]:
    """Jacobi verdict and stability margin (smallest conjugate-point determinant, 1 at
    the tip, <= 0 unstable) at the loop solver's last solution
    (:meth:`TubeLoopSolver.stability`)."""
    return loop.stability()


@dataclass
class Ctr5PlantCounters:
    """Plant event counts."""

    contact_solves: int = 0
    hard_stops: int = 0
    stability_checks: int = 0


class Ctr5Slave(SlaveStateAccess):
    """Simulated N-tube slave (implements :class:`~flexteleop.spatial.interfaces.Slave` with
    J joints).

    Parameters
    ----------
    robot : TubeRobot
        The real robot (tubes, torsional stiffness, translation groups).
    joints : array_like, shape (J,)
        Initial robot joints ``[α_1 … α_N, β_g …]``, rad and m.
    environment : Environment
        Tissue model (default free space).
    joint_load : bool
        Feed the tip force back to the joints, ``τ_load = J_pᵀ fe``.
    stability_every : int
        Run the Jacobi stability test every this many ticks (0: never).
    """

    def __init__(self, robot: TubeRobot, joints: ArrayLike, *,
                 environment: Environment | None = None, joint_load: bool = True,
                 stability_every: int = 50) -> None:
        self.robot = robot
        self.n_joints = robot.n_joints
        self.environment: Environment = environment if environment is not None else CtrFreeSpace()
        self.joint_load = bool(joint_load)
        self.stability_every = check_count("stability_every", stability_every, 0)
        th = as_vector("joints", joints, self.n_joints)
        self._theta, moved = project_joints(robot, th)
        if moved:
            raise ParameterError("joints", f"{th.tolist()} is outside the joint limits")
        self._theta_dot = np.zeros(self.n_joints)
        self._t = 0.0
        self._ticks = 0
        self._force = np.zeros(3)
        self.counters = Ctr5PlantCounters()
        self.stable = True
        self.stability_margin = 1.0
        self._loop = robot.solver()
        self._drives = MasslessDrives()
        self._solve()
        self._check_stability()

    # -- Slave protocol (time, backbone, joint_positions, tip_force: SlaveStateAccess) --
    def advance(self, command: JointCommand, dt: float) -> None:
        """Hold ``command`` for ``dt`` s: integrate the joints exactly, re-solve the tubes.

        Raises
        ------
        SimulationDivergedError
            Non-finite state, no equilibrium under the contact force, or an unstable
            (snapping) equilibrium at a stability check; carries the time.
        """
        dt = check_positive("dt", dt)
        self._theta, self._theta_dot = self._drives.advance(self._theta, command, self._load(),
                                                            dt)
        self._t += dt
        self._ticks += 1
        if not np.all(np.isfinite(self._theta)):
            raise SimulationDivergedError("slave joint state became non-finite", self._t)
        self._theta, moved = project_joints(self.robot, self._theta)
        if moved:
            self.counters.hard_stops += 1
        self._solve()
        if self.stability_every and self._ticks % self.stability_every == 0:
            self._check_stability()

    # -- internals ----------------------------------------------------------------------
    def _beta(self) -> Array:
        return self.robot.tube_translations(self._theta[self.robot.n_tubes:])

    def _tip(self, force: Array) -> Array:
        try:
            return self._loop.solve(self._theta[: self.robot.n_tubes], self._beta(), force)
        except ConvergenceError as exc:
            raise SimulationDivergedError(
                f"slave tubes have no equilibrium under tip force {np.round(force, 6)} N "
                f"({exc})", self._t) from exc

    def _load(self) -> Array:
        if not self.joint_load or not np.any(self._force):
            return np.zeros(self.n_joints)
        return self._loop.position_jacobian().T @ self._force

    def _solve(self) -> None:
        env = self.environment
        zero = np.zeros(3)
        c0 = env.contact(self._tip(zero))
        if c0.depth <= 0.0:
            self._force = zero
            self._backbone = loop_backbone(self._loop)
            return
        self.counters.contact_solves += 1
        force_of = getattr(env, "force", None)
        if force_of is not None:
            self._force = self._contact_newton(force_of, c0.stiffness * c0.depth
                                               * np.asarray(c0.normal, dtype=np.float64))
        else:
            self._force = self._contact_normal(c0)
        self._tip(self._force)
        self._backbone = loop_backbone(self._loop)

    #: Contact fixed point tolerance: ``|f − F(tip(f))| <= CONTACT_ATOL_N + CONTACT_RTOL |f|``.
    CONTACT_ATOL_N = 1e-10
    CONTACT_RTOL = 1e-8

    def _contact_newton(self, force_of: Callable[[Array], Array], f_start: Array) -> Array:
        """Solve ``f = F(tip(f))`` for the conservative tissue force ``F = −∇U``
        (``spatial.environment``: normal spring plus the tangential part where the stiffness
        varies) by Newton's method on ``r(f) = f − F(tip(f))`` with the chord Jacobian
        ``I − D C`` (``D = ∂F/∂x`` by central differences of ``F``, step 1e-7 m;
        ``C`` the tip compliance of the tube equilibrium at the start, implicit-function
        theorem) and step halving on ``|r|``. Starts from the previous tick's force when
        in contact, else the normal spring at the unloaded tip ``f_start`` (N)."""
        F = force_of
        f = self._force.copy() if np.any(self._force) else np.asarray(f_start, dtype=np.float64)

        def resid(fv: Array) -> tuple[Array, Array]:
            x = self._tip(fv)
            return fv - np.asarray(F(x), dtype=np.float64), x

        r, x = resid(f)
        comp = loop_sensitivity(self._loop)[1][:3, :3]
        hx = 1e-7
        dmat = np.empty((3, 3))
        for i in range(3):
            e = np.zeros(3)
            e[i] = hx
            dmat[:, i] = (np.asarray(F(x + e)) - np.asarray(F(x - e))) / (2.0 * hx)
        jmat = np.eye(3) - dmat @ comp
        for _ in range(40):
            rn = float(np.linalg.norm(r))
            tol = self.CONTACT_ATOL_N + self.CONTACT_RTOL * float(np.linalg.norm(f))
            if rn <= tol:
                return f
            step = np.linalg.solve(jmat, -r)
            lam = 1.0
            for _ in range(12):
                f_new = f + lam * step
                r_new, _ = resid(f_new)
                if float(np.linalg.norm(r_new)) < rn:
                    break
                lam *= 0.5
            else:
                if rn <= 100.0 * tol:   # the tube solver's noise floor (stiff tissue)
                    return f
                raise SimulationDivergedError(
                    "contact force fixed point lost (no descent): the tube equilibrium may "
                    "have jumped between branches (the robot snapped)", self._t)
            f, r = f_new, r_new
        raise SimulationDivergedError("contact force fixed point did not converge", self._t)

    def _contact_normal(self, c0: object) -> Array:
        """The normal-spring fixed point ``λ = k depth(tip(λ n))`` along the contact
        normal (``brentq``), for an environment without ``force``."""
        env = self.environment
        normal = np.asarray(c0.normal, dtype=np.float64)  # type: ignore[attr-defined]
        lam = 0.0
        for _ in range(20):
            def g(lam_: float, n: Array = normal) -> float:
                c = env.contact(self._tip(lam_ * n))
                return lam_ - c.stiffness * c.depth

            hi = max(c0.stiffness * c0.depth, 1e-12)  # type: ignore[attr-defined]
            tries = 0
            while g(hi) < 0.0:
                hi *= 2.0
                tries += 1
                if tries > 30:
                    raise SimulationDivergedError("contact force fixed point has no bracket",
                                                  self._t)
            try:
                lam = float(brentq(g, 0.0, hi, xtol=1e-13, rtol=1e-12))
            except ValueError:  # g changed between calls: the warm solver switched branch
                raise SimulationDivergedError(
                    "contact force fixed point lost: the tube equilibrium jumped between "
                    "branches (the robot snapped)", self._t) from None
            n_new = np.asarray(env.contact(self._tip(lam * normal)).normal, dtype=np.float64)
            if float(np.linalg.norm(n_new - normal)) < 1e-10:
                break
            normal = n_new
        else:
            raise SimulationDivergedError("contact normal iteration did not converge", self._t)
        return np.asarray(lam * normal, dtype=np.float64)

    def _check_stability(self) -> None:
        self.counters.stability_checks += 1
        self.stable, self.stability_margin = loop_stability(self._loop)
        if not self.stable:
            raise SimulationDivergedError(
                f"the slave reached an unstable equilibrium (stability margin "
                f"{self.stability_margin:.3g}): it would snap", self._t)
