"""The simulated CTR slave: joint drives + Cosserat backbone in contact with tissue.

Joints ``θ = [θ1, θ2, l]`` are driven by drives that apply the affine PD law of the
controller's :class:`~flexteleop.ctr.JointCommand`. Two actuation models:

* :class:`MasslessJoints` (the paper's Sec. IV-E case, "no mass and damping"): with no
  inertia the drive effort balances the load, ``0 = τ + τ_load`` with
  ``τ = −Kc3 (θ − θd) − Kc4 (θ̇ − θ̇d)`` (negative feedback; the paper prints
  ``+Kc3(θ − θd)``, reading note 6). Hence the first-order lag
  ``θ̇ = θ̇d − Kc4⁻¹ (Kc3 (θ − θd) − τ_load)``.
* :class:`JointDynamics`: ``J θ̈ + b θ̇ = τ + τ_load``.

Both are linear in the joint state while the command and the load are held, so each
controller period is integrated exactly (matrix exponential of the augmented system,
``scipy.linalg.expm``).

The backbone is the Cosserat rod of :mod:`flexteleop.mechanics.rod` whose precurvature is the
kinematic-model curvature of the tube pair at the current joints (eqs. (12), (14)), and
whose tip load is the tissue force, itself a function of the tip position. That fixed
point is solved along the contact normal with ``scipy.optimize.brentq`` (plus an outer
update of the normal for curved surfaces). The load on the joints is the virtual-work
map of the tip force through the kinematic Jacobian, ``τ_load = J(θ)ᵀ fe``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from flexteleop._validation import as_vector, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.errors import ConvergenceError, ParameterError, SimulationDivergedError
from flexteleop.mechanics.rod import Rod, RodSolver
from flexteleop.mechanics.tubes.pair import TubePair, resultant_curvature, tip_jacobian
from flexteleop.spatial.drives import (
    ExactDiscretizer,
    MasslessDrives,
    SlaveStateAccess,
    with_input_identity,
)
from flexteleop.spatial.environment import CtrFreeSpace
from flexteleop.spatial.interfaces import Array, Environment, JointCommand, SlaveBackbone

__all__ = [
    "CtrSlave", "JointDynamics", "MasslessJoints", "RodMethod", "SlaveState",
    "euler_buckling_load",
]

#: ``method`` of :func:`flexteleop.mechanics.rod.solve_rod`.
RodMethod = Literal["exact", "one_pass"]


@dataclass(frozen=True)
class MasslessJoints:
    """Massless, frictionless joints: the drive's PD balances the load at every instant."""


@short_repr
@dataclass(frozen=True)
class JointDynamics:
    """Joint inertia and viscous friction, ``J θ̈ + b θ̇ = τ + τ_load``.

    Parameters
    ----------
    inertia : array_like, shape (3,)
        ``[J1, J2, m_l]``: kg·m², kg·m², kg.
    damping : array_like, shape (3,)
        ``[b1, b2, b_l]``: N·m·s/rad, N·m·s/rad, N·s/m.
    """

    inertia: ArrayLike = (1e-5, 1e-5, 0.05)
    damping: ArrayLike = (1e-4, 1e-4, 1.0)

    def __post_init__(self) -> None:
        j = as_vector("inertia", self.inertia, 3)
        b = as_vector("damping", self.damping, 3)
        if np.any(j <= 0):
            raise ParameterError("inertia", "must be > 0")
        if np.any(b < 0):
            raise ParameterError("damping", "must be >= 0")
        object.__setattr__(self, "inertia", j)
        object.__setattr__(self, "damping", b)


@short_repr
@dataclass(frozen=True)
class SlaveState:
    """Snapshot of the simulated slave (ground truth, never given to the controller).

    Parameters
    ----------
    t : float
        s.
    joints, joint_velocities : ndarray, shape (3,)
        rad, rad, m and rad/s, rad/s, m/s.
    tip_force : ndarray, shape (3,)
        Force the tissue applies to the tip, N (base frame).
    tip : ndarray, shape (3,)
        True tip position, m.
    """

    t: float
    joints: Array
    joint_velocities: Array
    tip_force: Array
    tip: Array


def euler_buckling_load(stiffness: ArrayLike, length: float) -> float:
    """Euler load of a straight clamped-free column, ``π² EI_min / (4 l²)``, N.

    Parameters
    ----------
    stiffness : array_like, shape (3,)
        Rod stiffness diagonal ``[EI, EI, GJ]``, N·m².
    length : float
        m.
    """
    k = np.asarray(stiffness, dtype=np.float64)
    return float(math.pi**2 * min(k[0], k[1]) / (4.0 * length**2))


@dataclass
class _Counters:
    contact_solves: int = 0
    hard_stops: int = 0


class CtrSlave(SlaveStateAccess):
    """Simulated concentric-tube slave (implements :class:`~flexteleop.ctr.Slave`).

    Parameters
    ----------
    pair : TubePair
        The real tube pair (stiffness, precurvature, joint limits).
    joints : array_like, shape (3,)
        Initial joints ``[θ1, θ2, l]``, rad, rad, m.
    environment : Environment
        Tissue model (default free space).
    actuation : MasslessJoints or JointDynamics
        Joint model.
    n_nodes : int
        Nodes of the backbone rod model.
    joint_load : bool
        Feed the tip force back to the joints, ``τ_load = J(θ)ᵀ fe`` (True), or ideal
        non-backdrivable joints (False).
    buckling_factor : float
        Raise :class:`SimulationDivergedError` when the compressive tip force along the
        tip tangent exceeds ``buckling_factor`` times :func:`euler_buckling_load`.
    rod_method : {"exact", "one_pass"}
        Passed to :func:`flexteleop.mechanics.rod.solve_rod` as ``method``.
    """

    def __init__(
        self,
        pair: TubePair,
        joints: ArrayLike,
        *,
        environment: Environment | None = None,
        actuation: MasslessJoints | JointDynamics | None = None,
        n_nodes: int = 41,
        joint_load: bool = True,
        buckling_factor: float = 1.0,
        rod_method: RodMethod = "exact",
    ) -> None:
        self.pair = pair
        self.environment: Environment = environment if environment is not None else CtrFreeSpace()
        self.actuation = actuation if actuation is not None else MasslessJoints()
        if int(n_nodes) < 3:
            raise ParameterError("n_nodes", f"must be >= 3, got {n_nodes}")
        self.n_nodes = int(n_nodes)
        self.joint_load = bool(joint_load)
        self.buckling_factor = check_positive("buckling_factor", buckling_factor)
        self.rod_method: RodMethod = rod_method
        self._exact = rod_method == "exact"
        self._stiffness = np.diag(np.asarray(pair.stiffness_matrix, dtype=np.float64)).copy()
        self._t = 0.0
        self._theta = as_vector("joints", joints, 3).copy()
        self._theta_dot = np.zeros(3)
        self._force = np.zeros(3)
        self.counters = _Counters()
        self._drives = MasslessDrives()
        self._discrete = ExactDiscretizer()
        self._clamp_length()
        if not self._theta[2] > 0.0:
            raise ParameterError(
                "joints", f"the translation l must be > 0 m (after the joint limits), got "
                f"{self._theta[2]:.6g} m")
        self._solve_backbone()

    # -- Slave protocol (time, backbone, joint_positions, tip_force: SlaveStateAccess) --
    def advance(self, command: JointCommand, dt: float) -> None:
        """Hold ``command`` for ``dt`` seconds, integrate the joints exactly, re-solve the rod.

        Raises
        ------
        SimulationDivergedError
            Non-finite joint state, or the backbone cannot be solved under the contact
            force (buckling or solver failure); carries the time.
        """
        dt = check_positive("dt", dt)
        tau_load = self._load()
        if isinstance(self.actuation, MasslessJoints):
            self._advance_massless(command, tau_load, dt)
        else:
            self._advance_dynamic(command, tau_load, dt)
        self._t += dt
        if not (np.all(np.isfinite(self._theta)) and np.all(np.isfinite(self._theta_dot))):
            raise SimulationDivergedError("slave joint state became non-finite", self._t)
        self._clamp_length()
        if not self._theta[2] > 0.0:
            raise SimulationDivergedError(
                f"the controller drove the tube pair back to length {self._theta[2]:.3g} m "
                f"(hard stop at length_min = {self.pair.limits.length_min:g} m, joint target "
                f"l_d = {command.theta_d[2]:.3g} m): no backbone is left to solve",
                self._t)
        self._solve_backbone()

    # -- extra accessors (simulation bookkeeping, not for controllers) ------------------
    def joint_velocities(self) -> Array:
        """Joint velocities, shape (3,), rad/s, rad/s, m/s."""
        return self._theta_dot.copy()

    def state(self) -> SlaveState:
        """Ground-truth snapshot."""
        return SlaveState(
            self._t,
            self._theta.copy(),
            self._theta_dot.copy(),
            self._force.copy(),
            self._backbone.positions[-1].copy(),
        )

    # -- internals ----------------------------------------------------------------------
    def _load(self) -> Array:
        if not self.joint_load or not np.any(self._force):
            return np.zeros(3)
        return tip_jacobian(self.pair, self._theta).T @ self._force

    def _advance_massless(self, cmd: JointCommand, tau_load: Array, dt: float) -> None:
        self._theta, self._theta_dot = self._drives.advance(self._theta, cmd, tau_load, dt)

    def _advance_dynamic(self, cmd: JointCommand, tau_load: Array, dt: float) -> None:
        act = cast(JointDynamics, self.actuation)
        jinv = np.diag(1.0 / np.asarray(act.inertia))
        k = np.asarray(cmd.stiffness, dtype=np.float64)
        d = np.asarray(cmd.damping, dtype=np.float64)
        b_f = np.diag(np.asarray(act.damping))
        # x = [θ, θ̇]:  θ̈ = J⁻¹(−K(θ − θd) − D(θ̇ − θ̇d) − b θ̇ + τ_load)
        a = np.zeros((6, 6))
        a[:3, 3:] = np.eye(3)
        a[3:, :3] = -jinv @ k
        a[3:, 3:] = -jinv @ (d + b_f)
        u = np.concatenate([np.zeros(3), jinv @ (k @ cmd.theta_d + d @ cmd.theta_dot_d + tau_load)])
        phi = self._discrete(with_input_identity(a), dt)
        x0 = np.concatenate([self._theta, self._theta_dot])
        x1 = phi[:6, :6] @ x0 + phi[:6, 6:] @ u
        self._theta, self._theta_dot = x1[:3].copy(), x1[3:].copy()

    def _clamp_length(self) -> None:
        lim = self.pair.limits
        lo = float(lim.length_min)
        hi = math.inf if lim.length_max is None else float(lim.length_max)
        if self._theta[2] < lo or self._theta[2] > hi:
            self._theta[2] = min(max(self._theta[2], lo), hi)
            self._theta_dot[2] = 0.0
            self.counters.hard_stops += 1

    def _rod(self) -> Rod:
        kappa = np.asarray(resultant_curvature(self.pair, self._theta[0], self._theta[1]))
        return Rod(
            length=float(self._theta[2]),
            stiffness=self._stiffness,
            precurvature=np.asarray(kappa, dtype=np.float64),
            n_nodes=self.n_nodes,
        )

    def _fail(self, force: Array, exc: Exception) -> SimulationDivergedError:
        return SimulationDivergedError(
            f"slave backbone cannot be solved under tip force {np.round(force, 6)} N "
            f"(buckled or rod solver failure: {exc})",
            self._t,
        )

    def _tip(self, solver: RodSolver, force: Array) -> Array:
        try:
            return solver.tip_position(force, exact=self._exact)
        except ConvergenceError as exc:
            raise self._fail(force, exc) from exc

    def _shape(self, solver: RodSolver, force: Array) -> SlaveBackbone:
        try:
            sol = solver.solve(force, method=self.rod_method)
        except ConvergenceError as exc:
            raise self._fail(force, exc) from exc
        return SlaveBackbone(
            np.asarray(sol.s_m), np.asarray(sol.positions_m), np.asarray(sol.rotations)
        )

    def _solve_backbone(self) -> None:
        solver = RodSolver(self._rod())
        env = self.environment
        zero = np.zeros(3)
        c0 = env.contact(self._tip(solver, zero))
        if c0.depth <= 0.0:
            self._backbone, self._force = self._shape(solver, zero), zero
            return
        self.counters.contact_solves += 1
        normal = np.asarray(c0.normal, dtype=np.float64)
        lam = 0.0
        for _ in range(20):
            def g(lam_: float, n: Array = normal) -> float:
                c = env.contact(self._tip(solver, lam_ * n))
                return lam_ - c.stiffness * c.depth

            # g(0) < 0 (penetrating); pushing out along n reduces the depth, so g(k·d0) >= 0
            # for a uniform k. Expand the bracket otherwise (varying k), with a buckling check.
            hi = max(c0.stiffness * c0.depth, 1e-12)
            tries = 0
            while g(hi) < 0.0:
                self._check_buckling(hi * normal, self._shape(solver, hi * normal))
                hi *= 2.0
                tries += 1
                if tries > 30:
                    raise SimulationDivergedError(
                        "contact force fixed point has no bracket", self._t
                    )
            lam = float(brentq(g, 0.0, hi, xtol=1e-12, rtol=1e-12))
            tip = self._tip(solver, lam * normal)
            n_new = np.asarray(env.contact(tip).normal, dtype=np.float64)
            if float(np.linalg.norm(n_new - normal)) < 1e-10:
                break
            normal = n_new
        else:
            raise SimulationDivergedError("contact normal iteration did not converge", self._t)
        self._force = self._conservative_force(solver, lam * normal)
        bb = self._shape(solver, self._force)
        self._check_buckling(self._force, bb)
        self._backbone = bb

    def _conservative_force(self, solver: RodSolver, f0: Array) -> Array:
        """The full contact force of an energy-based environment (its
        ``force(position)``: normal spring plus the tangential part where the stiffness
        varies): the tip ``x`` with ``x = tip(F(x))``, by damped Newton in the tip
        position from the normal solution ``tip(f0)`` (Jacobian ``I − (∂tip/∂f)(∂F/∂x)``
        by central differences, steps limited to a quarter of the initial depth, so the
        rod is only ever loaded with forces the tissue can produce). Returns ``f0`` for
        an environment without ``force`` or where the tangential part vanishes.
        Where the rest state is not unique this picks the one reached from the normal
        solution.
        """
        force_fn = getattr(self.environment, "force", None)
        if force_fn is None:
            return f0

        def forces(x: Array) -> Array:
            return np.asarray(force_fn(x), dtype=np.float64)

        x = self._tip(solver, f0)
        f = forces(x)
        if float(np.linalg.norm(f - f0)) <= 1e-12 + 1e-10 * float(np.linalg.norm(f0)):
            return f0
        depth0 = max(float(self.environment.contact(x).depth), 1e-6)
        radius = 0.25 * depth0

        def resid(x_: Array) -> tuple[Array, Array]:
            f_ = forces(x_)
            return x_ - self._tip(solver, f_), f_

        h, f = resid(x)
        tol = 1e-12  # m
        comp: Array | None = None  # rod compliance ∂tip/∂f, refreshed when progress stalls
        improved = False
        for _ in range(300):
            if comp is None or not improved:
                hf = 1e-6 * max(float(np.linalg.norm(f)), 1e-3)
                tip_f = x - h
                comp = np.zeros((3, 3))
                for i in range(3):
                    e = np.zeros(3)
                    e[i] = hf
                    comp[:, i] = (self._tip(solver, f + e) - tip_f) / hf
            hx = 1e-8
            hess = np.zeros((3, 3))
            for i in range(3):
                e = np.zeros(3)
                e[i] = hx
                hess[:, i] = (forces(x + e) - forces(x - e)) / (2 * hx)
            jac = np.eye(3) - comp @ hess
            # jac = C (C^-1 + Hess U): similar to a symmetric matrix, real eigenvalues; all
            # > 0 iff the rest state there is stable (rod + tissue energy at a minimum).
            eig_c, vec_c = np.linalg.eig(jac)
            eig, vec = np.real(eig_c), np.real(vec_c)
            stable = bool(np.min(eig) > 0.0)
            if float(np.linalg.norm(h)) <= tol:
                if stable:
                    return f
                # an unstable rest state (e.g. balanced on a hard spot): leave it along
                # its unstable direction
                v = vec[:, int(np.argmin(eig))]
                x = x + 0.1 * radius * v / float(np.linalg.norm(v))
                h, f = resid(x)
                continue
            # Saddle-free Newton: Newton where the rest state would be stable; along an
            # unstable direction (e.g. the tip on top of a hard spot) the step is reversed,
            # so it slides off towards lower total energy instead of climbing the saddle.
            lam = np.maximum(np.abs(eig), 1e-3 * float(np.abs(eig).max()))
            step = -vec @ (np.linalg.solve(vec, h) / lam)
            norm = float(np.linalg.norm(step))
            if norm > radius:
                step *= radius / norm
            h0 = float(np.linalg.norm(h))
            t = 1.0
            while True:
                h_new, f_new = resid(x + t * step)
                if float(np.linalg.norm(h_new)) < h0 or t < 1.0 / 64.0 or not stable:
                    break
                t *= 0.5
            improved = float(np.linalg.norm(h_new)) < 0.5 * h0
            x, h, f = x + t * step, h_new, f_new
        raise SimulationDivergedError(
            "tip contact with the tangential (energy-gradient) force not found "
            f"(tip residual {float(np.linalg.norm(h)):.3g} m after 300 steps)", self._t)

    def _check_buckling(self, force: Array, bb: SlaveBackbone) -> None:
        tangent = bb.rotations[-1][:, 2]
        compressive = float(-np.dot(force, tangent))
        p_cr = euler_buckling_load(self._stiffness, float(self._theta[2]))
        if compressive > self.buckling_factor * p_cr:
            raise SimulationDivergedError(
                f"compressive tip force {compressive:.4g} N exceeds {self.buckling_factor:g} x "
                f"the Euler buckling load {p_cr:.4g} N of the tube pair: the rod model "
                "buckles",
                self._t,
            )



