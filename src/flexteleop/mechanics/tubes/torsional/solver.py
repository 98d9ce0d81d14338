"""Solving the N-tube torsional model: one-off solves, the loop solver, sensitivities.

See ``docs/tubes.md``. Equations: Rucker, Jones & Webster, IEEE T-RO 26(5) 2010,
eqs. (6)–(12) and Dupont, Lock, Itkowitz & Butler, IEEE T-RO 26(2) 2010, eqs. (3)–(11),
written in the backbone's Bishop frame and integrated from the tip to the base.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexteleop.core.reprs import short_repr
from flexteleop.core.types import BoolArray, FloatArray

from ...._validation import as_vector, check_allocation, check_positive
from ....errors import ConvergenceError, ParameterError
from ..._aliases import deprecated_aliases
from ...rod._solve import _check_max_iter
from . import _kernels as K

if TYPE_CHECKING:
    from .robot import TubeRobot

__all__ = ["TubeLoopSolver", "TubeSolution", "solve_tubes"]

_STATUS_TEXT = {
    K.STATUS_CONVERGED: "converged",
    K.STATUS_MAX_ITER: "Newton iteration did not converge",
    K.STATUS_NONFINITE: "the state became non-finite (load far too large?)",
    K.STATUS_UNDER_RESOLVED: "under-resolved: a step rotates the frame by more than "
    f"{K.MAX_ROTATION_PER_STEP} rad; decrease max_step_m",
    K.STATUS_SINGULAR: "singular Jacobian in the Newton iteration",
}

#: Stations sampled on the transmission segment [β_min, 0] by the stability test.
N_TRANSMISSION_SAMPLES = 64
_FD_EPS = 1e-7
#: Jacobian and compliance are differentiated on a grid this many times coarser than the
#: solve's: derivatives need far less accuracy than positions (relative error ~ (2h)^4:
#: 1e-6..1e-5 of the largest entry at the fig5 grid, the larger under 0.3 N tip loads;
#: tested against differences of full solves) and this halves their cost.
SENSITIVITY_COARSENING = 2.0


class _Problem:
    """Packed arrays of one (robot, joints, loads) problem; reusable buffers."""

    def __init__(self, robot: TubeRobot) -> None:
        a = robot.packed
        self.robot = robot
        self.n = robot.n_tubes
        self.kb = a.bending_stiffness_Nm2
        self.kt = a.torsional_stiffness_Nm2
        self.length = a.length_m
        self.sec_a = a.section_start_m
        self.sec_b = a.section_end_m
        self.sec_u = a.section_precurvature_per_m
        self.nsec = a.n_sections
        self.lin_density = a.linear_density_kg_per_m
        self.h = float(robot.max_step_m)
        cap = int(a.max_breaks)
        # the backbone (TubeSolution) stores every node of the longest exposed length: a
        # tiny max_step_m is refused here instead of exhausting memory (and time)
        check_allocation("max_step_m", float(np.max(self.length)) / self.h + cap,
                         K.NODE_WIDTH_BASE + 2 * self.n, hint="increase max_step_m")
        self.seg_s = np.zeros(cap)
        self.seg_n = np.zeros(cap - 1, dtype=np.int64)
        self.seg_p = np.zeros((cap - 1, self.n), dtype=np.uint8)
        self.seg_u = np.zeros((cap - 1, self.n, 2))
        self.seg_f = np.zeros((cap - 1, 3))
        self.nseg = 0
        self._coarse: _Problem | None = None
        self._no_ref = np.zeros(1, dtype=np.int64)
        self.alpha = np.zeros(self.n)
        self.beta = np.zeros(self.n)
        self.F = np.zeros(3)
        self.M = np.zeros(3)
        self.f_dist = np.zeros(3)
        self.gravity = np.zeros(3)

    def set(self, alpha: FloatArray, beta: FloatArray, F: FloatArray,
            M: FloatArray) -> None:
        self.alpha[:] = alpha
        self.beta[:] = beta
        self.F[:] = F
        self.M[:] = M
        self.nseg = K.build_segments(self.beta, self.length, self.sec_a, self.sec_b,
                                     self.sec_u, self.nsec, self.lin_density, self.f_dist,
                                     self.gravity, self.h, self.seg_s, self.seg_n, self.seg_p,
                                     self.seg_u, self.seg_f, self._no_ref, 0)

    def coarse(self) -> _Problem | None:
        """The same problem on a COARSE_FACTOR times coarser grid (cached), or None."""
        if self._coarse is None:
            import dataclasses

            c = _Problem(dataclasses.replace(self.robot,
                                             max_step_m=self.h * COARSE_FACTOR))
            c._coarse = c  # no coarser level
            self._coarse = c
        return None if self._coarse is self else self._coarse

    @property
    def n_nodes(self) -> int:
        return int(self.seg_n[: self.nseg].sum()) + 1

    def args(self) -> tuple[Any, ...]:
        return (self.alpha, self.beta, self.F, self.M, self.kb, self.kt, self.seg_s,
                self.seg_n, self.seg_p, self.seg_u, self.seg_f, self.nseg)

    def run(self, x: FloatArray, RL0: FloatArray, store: bool = False
            ) -> tuple[FloatArray, FloatArray, FloatArray, int, int]:
        res = np.empty(self.n + 3)
        tip = np.empty(K.TIP_WIDTH)
        node = np.empty((self.n_nodes if store else 1, K.NODE_WIDTH_BASE + 2 * self.n))
        run = K.run_pass
        nn, _, st = run(x, RL0, *self.args(), res, tip, store, node)  # type: ignore[call-arg]
        return res, tip, node, nn, st

    def newton(self, x: FloatArray, RL0: FloatArray, J: FloatArray,
               have_J: bool, tol: float, max_iter: int) -> tuple[int, int, int, float]:
        res = np.empty(self.n + 3)
        tip = np.empty(K.TIP_WIDTH)
        a = self.args()
        st, it, passes, rn = K.newton(x, RL0, *a, J, have_J, tol, max_iter,  # type: ignore[call-arg]
                                      res, tip)
        return int(st), int(it), int(passes), float(rn)


def _cold_guess(pb: _Problem) -> tuple[FloatArray, FloatArray]:
    """Tube angles = actuator angles; tip frame from two fixed-point passes on R(0) = I."""
    x = np.zeros(pb.n + 3)
    x[3:] = pb.alpha
    RL0 = np.eye(3)
    E = np.empty((3, 3))
    for _ in range(2):
        res, _, _, _, st = pb.run(x, RL0)
        if st == K.STATUS_NONFINITE:
            break
        # R(0) = R_L G(0) = exp(v): the consistent tip frame would be exp(-v) R_L
        K.rodrigues(-res[0], -res[1], -res[2], E)
        RL0 = E @ RL0
    return x, RL0


#: A cold solve first converges on a grid this many times coarser (passes ~4x cheaper),
#: then polishes on the real grid from the coarse solution and Jacobian (1-2 iterations).
COARSE_FACTOR = 4.0


def _solve_cold(pb: _Problem, tol: float, max_iter: int,
                J_out: FloatArray | None = None
                ) -> tuple[FloatArray, FloatArray, int, int, int, float]:
    """Solve from rest: coarse grid first, then the real grid (see _solve_cold_grid)."""
    coarse = pb.coarse()
    J = np.zeros((pb.n + 3, pb.n + 3))
    if coarse is not None:
        coarse.f_dist[:] = pb.f_dist
        coarse.gravity[:] = pb.gravity
        coarse.set(pb.alpha, pb.beta, pb.F, pb.M)
        x, RL0, st, it, passes, _ = _solve_cold_grid(coarse, 1e-9, max_iter, J)
        if st == K.STATUS_CONVERGED:
            st2, it2, p2, rn = pb.newton(x, RL0, J, True, tol, max_iter)
            if st2 == K.STATUS_CONVERGED:
                if J_out is not None:
                    J_out[:] = J
                # passes on the coarse grid are reported as their fine-grid equivalents
                return x, RL0, st2, it + it2, int(passes / COARSE_FACTOR) + p2, rn
    return _solve_cold_grid(pb, tol, max_iter, J_out)


def _solve_cold_grid(pb: _Problem, tol: float, max_iter: int,
                     J_out: FloatArray | None = None, direct: bool = True
                     ) -> tuple[FloatArray, FloatArray, int, int, int, float]:
    """Newton from rest; if that fails, continuation from the aligned, unloaded robot.

    The continuation starts with every actuator at α_1 and no load, then moves the
    actuator angles linearly to their targets while ramping the loads (8, then 64 steps),
    warm-starting each step. It follows the equilibrium branch connected to the aligned
    robot, the physically reached one when the tubes are rotated from alignment; a step
    that fails (a fold: the branch ends and the robot snaps) is re-solved from rest.
    """
    F = pb.F.copy()
    M = pb.M.copy()
    alpha = pb.alpha.copy()
    x, RL0 = _cold_guess(pb)
    J = np.zeros((pb.n + 3, pb.n + 3))
    st, it, passes, rn = K.STATUS_MAX_ITER, 0, 0, np.inf
    if direct:
        st, it, passes, rn = pb.newton(x, RL0, J, False, tol, max_iter)
        if J_out is not None:  # the (Broyden-updated) Jacobian, for warm starts
            J_out[:] = J
        if st == K.STATUS_CONVERGED:
            return x, RL0, st, it, passes, rn
    total_it, total_p = it, passes
    a0 = np.full(pb.n, alpha[0])
    # Shortest relative rotations first (α_i − α_1 wrapped into [−π, π)): 2π turns of an
    # actuator give the same robot, and this path reaches the stable branch on the
    # near side of a snap; then the literal path.
    wrapped = alpha[0] + np.mod(alpha - alpha[0] + np.pi, 2.0 * np.pi) - np.pi
    for target, steps in ((wrapped, 8), (wrapped, 64), (alpha, 8), (alpha, 64)):
        ok = True
        for k in range(0, steps + 1):
            f = k / steps
            pb.alpha[:] = a0 + (target - a0) * f
            pb.F[:] = F * f
            pb.M[:] = M * f
            last = k == steps
            if k == 0:
                x, RL0 = _cold_guess(pb)
                st, it, passes, rn = pb.newton(x, RL0, J, False, tol, max_iter)
            else:
                st, it, passes, rn = pb.newton(x, RL0, J, True, tol if last else 1e-9,
                                               max_iter)
                if st != K.STATUS_CONVERGED:
                    x, RL0 = _cold_guess(pb)
                    st, it2, p2, rn = pb.newton(x, RL0, J, False, tol, max_iter)
                    it += it2
                    passes += p2
            total_it += it
            total_p += passes
            if st != K.STATUS_CONVERGED:
                ok = False
                break
            K.rebase(x, RL0)
        if ok:
            # θ enters the equations through sin/cos only, except in the transmission
            # residual: shift by the 2π turns removed from the target
            x[3:] += alpha - target
            break
    pb.F[:] = F
    pb.M[:] = M
    pb.alpha[:] = alpha
    if J_out is not None:
        J_out[:] = J
    return x, RL0, st, total_it, total_p, rn


def _stability(pb: _Problem, x: FloatArray, RL0: FloatArray
               ) -> tuple[bool, float, FloatArray, FloatArray]:
    """Jacobi test at ``(x, RL0)``: verdict, margin, stations (m) and det U along them.

    The Jacobi fields are derivatives with respect to the unknowns; with a tip-frame
    rotation vector ω ≠ 0 in ``x`` the rotation columns carry the SO(3) exponential's
    Jacobian, whose determinant ``2(1 − cos|ω|)/|ω|²`` scales det U(s) at every station.
    The conjugate points do not move, but the margin would depend on how the tip frame
    happens to be split between ``x`` and ``RL0`` (a one-off solve keeps ω, the loop
    solver folds it into R_L0). Folding ω first makes U(tip) = I, so the margin is
    det U(s) normalised to 1 at the tip for every caller.
    """
    x = x.copy()
    RL0 = RL0.copy()
    K.rebase(x, RL0)
    cap = pb.n_nodes + N_TRANSMISSION_SAMPLES + 1
    dets = np.empty(cap)
    s = np.empty(cap)
    # one scale for all conjugate variables keeps UᵀV symmetric: L / ΣEI (rad per N·m)
    lam = float(pb.seg_s[pb.nseg] / pb.kb.sum())
    a = pb.args()
    m, crossings = K.stability_dets(x, RL0, *a, 1e-6,  # type: ignore[call-arg]
                                    N_TRANSMISSION_SAMPLES, dets, s, lam)
    d = dets[:m].copy()
    if crossings < 0 or m == 0:
        return False, float("nan") if m == 0 else float(np.min(d)), s[:m].copy(), d
    return int(crossings) == 0, float(np.min(d)), s[:m].copy(), d


@deprecated_aliases(
    s="s_m", positions="positions_m", tube_angles="tube_angles_rad",
    tube_torsions="tube_torsions_rad_per_m", curvature="curvature_per_m",
    internal_force="internal_force_N", internal_moment="internal_moment_Nm",
    residual="residual_rad", stability_s="stability_s_m")
@short_repr
@dataclass(frozen=True, eq=False)
class TubeSolution:
    """Static equilibrium of a concentric tube robot (frozen; arrays read-only).

    Node 0 is the base (s = 0), the last node the innermost tube's tip. The backbone
    frame is the Bishop (twist-free) frame with ``R(0) = I``; tube i's material frame is
    ``R(s) R_z(θ_i(s))``.

    Attributes
    ----------
    s_m : ndarray, shape (n,), m
        Arc length of the nodes (breaks at every tube end and precurvature boundary).
    positions_m : ndarray, shape (n, 3), m
        Backbone positions r(s), base frame.
    rotations : ndarray, shape (n, 3, 3), dimensionless
        Backbone (Bishop) frames (orthonormal, no unit); columns = body axes in the base
        frame.
    tube_angles_rad : ndarray, shape (n, N), rad
        θ_i(s), angle of tube i's material frame about the backbone tangent; after a
        tube's distal end the value is frozen (and ``tube_present`` is False).
    tube_torsions_rad_per_m : ndarray, shape (n, N), rad/m
        u_iz(s) = θ_i'(s).
    tube_present : ndarray, shape (n, N), bool
    curvature_per_m : ndarray, shape (n, 3), 1/m
        Backbone curvature in the backbone frame (u_z = 0 in the Bishop frame).
    internal_force_N : ndarray, shape (n, 3), N
        Force the distal part exerts on the proximal part, base frame.
    internal_moment_Nm : ndarray, shape (n, 3), N·m
        Moment the distal part exerts on the proximal part, base frame.
    tip_position_m : ndarray, shape (3,), m
    tip_rotation : ndarray, shape (3, 3), dimensionless
        Innermost tube's material frame at its tip (columns = body axes, base frame).
    converged : bool
    stable : bool
        Jacobi (conjugate-point) test passed: the equilibrium is a strict local energy
        minimum (for dead loads; docs/tubes.md). False: it could snap.
    stability_margin : float
        Smallest conjugate-point determinant along s (it is 1 at the tip; <= 0 means a
        conjugate point was crossed).
    iterations : int
    residual_rad : float
        Norm of the boundary residual (rad) at the returned state.
    n_integrations : int
        Tip-to-base passes used (work counter).
    message : str
    stability_s_m : ndarray, shape (k,), m
        Stations of the Jacobi test, tip first (then the transmission down to min β).
    stability_det : ndarray, shape (k,), dimensionless
        det U(s) at those stations (1 at the tip).

    Notes
    -----
    The names without a unit (``s``, ``positions``, ``tube_angles``, ``tube_torsions``,
    ``curvature``, ``internal_force``, ``internal_moment``, ``residual``,
    ``stability_s``) are deprecated read-only aliases of the fields above.

    ``jacobian`` (6, 2N), ``joint_jacobian`` (6, J) and ``compliance`` (6, 6) are computed
    on first access (about 2N + 10 extra passes; ``joint_jacobian`` N + G + 10) and
    cached.
    """

    s_m: FloatArray
    positions_m: FloatArray
    rotations: FloatArray
    tube_angles_rad: FloatArray
    tube_torsions_rad_per_m: FloatArray
    tube_present: BoolArray
    curvature_per_m: FloatArray
    internal_force_N: FloatArray
    internal_moment_Nm: FloatArray
    tip_position_m: FloatArray
    tip_rotation: FloatArray
    converged: bool
    stable: bool
    stability_margin: float
    iterations: int
    residual_rad: float
    n_integrations: int
    message: str
    stability_s_m: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))
    stability_det: FloatArray = field(repr=False, default_factory=lambda: np.zeros(0))
    _ctx: Any = field(repr=False, default=None)

    @property
    def backbone_m(self) -> FloatArray:
        """Alias of :attr:`positions_m`, shape (n, 3), m."""
        return self.positions_m

    @cached_property
    def _sens(self) -> tuple[FloatArray, FloatArray]:
        return _sensitivity(*self._ctx)

    @property
    def jacobian(self) -> FloatArray:
        """∂(tip position, tip rotation)/∂(α_1..α_N, β_1..β_N), shape (6, 2N).

        Rows: position (m per rad or m per m), then the base-frame rotation vector of the
        tip frame (rad per ...), ``δR_tip = [δφ]× R_tip``. Loads are held fixed (dead).
        At an active joint limit a β column is the one-sided derivative for increasing β.
        """
        return self._sens[0]

    @cached_property
    def joint_jacobian(self) -> FloatArray:
        """The Jacobian in the robot's J joints (grouped translations), shape (6, J).

        A group column differentiates along the group's motion (all its tubes at once),
        not the sum of per-tube columns: tubes of a group whose ends coincide make the
        per-tube derivatives one-sided, and their sum is not the group's derivative.
        """
        pb, x, RL0 = self._ctx
        return _sensitivity(pb, x, RL0, _group_directions(pb.robot))[0]

    @property
    def compliance(self) -> FloatArray:
        """∂(tip position, tip rotation vector)/∂(tip force, tip moment), shape (6, 6).

        Units m/N, m/(N·m), rad/N, rad/(N·m); loads and rotations in the base frame.
        """
        return self._sens[1]


def _sensitivity(pb: _Problem, x: FloatArray, RL0: FloatArray,
                 bdir: FloatArray | None = None
                 ) -> tuple[FloatArray, FloatArray]:
    """Jacobian (6, N + nb) in (α, β along the columns of ``bdir``; default per tube) and
    compliance (6, 6) at ``x`` (implicit-function theorem)."""
    n = pb.n + 3
    N = pb.n
    if bdir is None:
        bdir = np.eye(N)
    nb = bdir.shape[1]
    # ω = 0 (fold it into R_L0): the kernel's shortcut for the ω columns needs it, and the
    # implicit-function derivatives do not depend on the parametrisation
    x = x.copy()
    RL0 = RL0.copy()
    K.rebase(x, RL0)
    Jx, Yx, Rq, Yq = _partials(pb, x, RL0, bdir, True)
    # implicit-function theorem: dy/dq = Y_q − Y_x J_x⁻¹ R_q ; r depends on α as −I rows
    Ra = np.zeros((n, N))
    Ra[3:, :] = -np.eye(N)
    R_all = np.hstack([Ra, Rq])
    Y_all = np.hstack([np.zeros((6, N)), Yq])
    D = Y_all - Yx @ np.linalg.solve(Jx, R_all)
    jac = D[:, : N + nb].copy()
    comp = D[:, N + nb:].copy()
    jac.setflags(write=False)
    comp.setflags(write=False)
    return jac, comp


def _group_directions(robot: TubeRobot) -> FloatArray:
    """β directions (N, G) of the robot's translation joints."""
    N = robot.n_tubes
    return np.ascontiguousarray(robot.joint_jacobian_matrix()[N:, N:])


def _partials(pb: _Problem, x: FloatArray, RL0: FloatArray,
              bdir: FloatArray, with_moment: bool
              ) -> tuple[FloatArray, FloatArray, FloatArray,
                         FloatArray]:
    """``(∂r/∂x, ∂y/∂x, ∂r/∂q, ∂y/∂q)`` at ``x`` (``K.sensitivities``; q = β along the
    columns of ``bdir``, F, and M if ``with_moment``), on the coarsened grid."""
    n = pb.n + 3
    nq = bdir.shape[1] + (6 if with_moment else 3)
    Jx = np.empty((n, n))
    Yx = np.empty((6, n))
    Rq = np.empty((n, nq))
    Yq = np.empty((6, nq))
    K.sensitivities(x, RL0, pb.alpha, pb.beta, pb.F, pb.M, pb.kb, pb.kt, pb.length, pb.sec_a,
                    pb.sec_b, pb.sec_u, pb.nsec, pb.lin_density, pb.f_dist, pb.gravity,
                    pb.h * SENSITIVITY_COARSENING, _FD_EPS, bdir, with_moment, Jx, Yx, Rq, Yq)
    return Jx, Yx, Rq, Yq


def _loads(name: str, v: ArrayLike | None) -> FloatArray:
    return np.zeros(3) if v is None else np.ascontiguousarray(as_vector(name, v, 3))


def _ro(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _make_solution(pb: _Problem, x: FloatArray, RL0: FloatArray, st: int,
                   it: int, passes: int, rn: float) -> TubeSolution:
    res, tip, node, nn, st_pass = pb.run(x, RL0, store=True)
    node = node[:nn][::-1]  # base first
    N = pb.n
    RL = np.empty((3, 3))
    K._rl(x, RL0, RL)
    G = node[:, K.NODE_G:K.NODE_G + 9].reshape(-1, 3, 3)
    R = np.einsum("ab,nbc->nac", RL, G)
    P = node[:, K.NODE_P:K.NODE_P + 3]
    pos = (P - P[0]) @ RL.T
    nb = node[:, K.NODE_N:K.NODE_N + 3]
    mb = node[:, K.NODE_M:K.NODE_M + 3]
    s = node[:, K.NODE_S]
    present = np.zeros((nn, N), dtype=bool)
    for i in range(N):
        present[:, i] = s <= pb.beta[i] + pb.length[i] + 1e-13
    curv = np.zeros((nn, 3))
    curv[:, :2] = node[:, K.NODE_U:K.NODE_U + 2]
    converged = st == K.STATUS_CONVERGED and st_pass == K.STATUS_CONVERGED
    msg = _STATUS_TEXT[st if st != K.STATUS_CONVERGED else st_pass]
    if converged:
        stable, margin, ss, dd = _stability(pb, x, RL0)
        if not stable:
            msg = ("converged to an unstable equilibrium (conjugate point: the robot could "
                   "snap)") if np.isfinite(margin) else "converged; stability test failed"
    else:
        stable, margin, ss, dd = False, -1.0, np.zeros(0), np.zeros(0)
    arrays = [s, pos, R, node[:, K.NODE_TH:K.NODE_TH + N], node[:, K.NODE_TH + N:K.NODE_TH + 2 * N],
              present, curv, np.einsum("nab,nb->na", R, nb), np.einsum("nab,nb->na", R, mb),
              tip[K.TIP_P:K.TIP_P + 3].copy(), tip[K.TIP_R:].reshape(3, 3).copy()]
    arrays = [_ro(np.array(a)) for a in arrays]
    for a in arrays:
        if a.dtype != bool and not np.all(np.isfinite(a)):
            raise ConvergenceError("tube solve produced non-finite values: " + msg)
    if not np.isfinite(margin):
        margin = -1.0
    names = ("s_m", "positions_m", "rotations", "tube_angles_rad", "tube_torsions_rad_per_m",
             "tube_present", "curvature_per_m", "internal_force_N", "internal_moment_Nm",
             "tip_position_m", "tip_rotation")
    # Any: mypy cannot match one value type of this dict to eleven differently typed fields.
    fields: dict[str, Any] = dict(zip(names, arrays, strict=True))
    return TubeSolution(**fields, converged=converged,
                        stable=stable, stability_margin=margin,
                        iterations=it, residual_rad=float(np.linalg.norm(res)),
                        n_integrations=passes, message=msg, stability_s_m=_ro(ss),
                        stability_det=_ro(dd), _ctx=(pb, x.copy(), RL0.copy()))


def solve_tubes(robot: TubeRobot, rotations_rad: ArrayLike, translations_m: ArrayLike,
                tip_force_N: ArrayLike | None = None, tip_moment_Nm: ArrayLike | None = None,
                *, distributed_force_N_per_m: ArrayLike | None = None,
                gravity_m_s2: ArrayLike | None = None, tol: float = 1e-12, max_iter: int = 50,
                raise_on_failure: bool = True) -> TubeSolution:
    """Static equilibrium of the tubes under tip and distributed dead loads.

    Parameters
    ----------
    robot : TubeRobot
    rotations_rad : array_like, shape (N,), rad
        Actuator rotations α_i (innermost first), about the base z axis.
    translations_m : array_like, shape (N,), m
        Actuator positions β_i <= 0; tube i occupies s ∈ [β_i, β_i + L_i].
    tip_force_N, tip_moment_Nm : array_like, shape (3,), optional
        Force (N) and moment (N·m) applied to the innermost tube's tip, **base frame**.
    distributed_force_N_per_m : array_like, shape (3,), optional
        Uniform dead load along the exposed backbone, N/m, base frame.
    gravity_m_s2 : array_like, shape (3,), optional
        Gravity, m/s², base frame (weight ρ A g of every tube present).
    tol : float
        Residual tolerance (rad) of the boundary conditions.
    max_iter : int
        Newton iterations.
    raise_on_failure : bool
        Raise :class:`~flexteleop.errors.ConvergenceError` when Newton fails (default);
        else return ``converged=False`` (finite arrays).

    Returns
    -------
    TubeSolution

    Raises
    ------
    ParameterError
        Bad shapes, non-finite values or joints outside the limits.
    ConvergenceError
        No converged equilibrium (``raise_on_failure``).

    References
    ----------
    Rucker, Jones & Webster, IEEE T-RO 26(5):769–780, 2010; Dupont, Lock, Itkowitz &
    Butler, IEEE T-RO 26(2):209–225, 2010.
    """
    alpha, beta = robot.check_joints(rotations_rad, translations_m)
    F = _loads("tip_force_N", tip_force_N)
    M = _loads("tip_moment_Nm", tip_moment_Nm)
    tol = check_positive("tol", tol)
    max_iter = _check_max_iter(max_iter)
    pb = _Problem(robot)
    pb.f_dist[:] = _loads("distributed_force_N_per_m", distributed_force_N_per_m)
    pb.gravity[:] = _loads("gravity_m_s2", gravity_m_s2)
    pb.set(alpha, beta, F, M)
    x, RL0, st, it, passes, rn = _solve_cold(pb, tol, max_iter)
    if st != K.STATUS_CONVERGED and raise_on_failure:
        raise ConvergenceError(f"tube solve failed: {_STATUS_TEXT[st]} "
                               f"(residual {rn:.3g} rad after {it} iterations)")
    sol = _make_solution(pb, x, RL0, st, it, passes, rn)
    if sol.converged and not sol.stable:
        # Newton from rest landed on an unstable branch: look for the stable equilibrium
        # connected to the aligned robot by continuation, and keep it if it is stable.
        x2, RL2, st2, it2, p2, rn2 = _solve_cold_grid(pb, tol, max_iter, direct=False)
        if st2 == K.STATUS_CONVERGED:
            sol2 = _make_solution(pb, x2, RL2, st2, it + it2, passes + p2, rn2)
            if sol2.stable:
                sol = sol2
    if not sol.converged and raise_on_failure:
        raise ConvergenceError(f"tube solve failed: {sol.message}")
    return sol


@short_repr
@dataclass(frozen=True, eq=False)
class LoopSnapshot:
    """Warm-start state of a :class:`TubeLoopSolver` (:meth:`TubeLoopSolver.snapshot`).

    Parameters
    ----------
    x : ndarray, shape (N + 3,)
        Unknowns: tip-frame rotation vector (rad) and the tubes' distal angles (rad).
    tip_frame : ndarray, shape (3, 3)
        Reference tip frame ``R_L0``.
    jacobian : ndarray, shape (N + 3, N + 3)
        Newton (Broyden) Jacobian of the residual.
    alpha_prev : ndarray, shape (N,)
        Tube rotations of the state, rad.
    have : bool
        The state is a solution (else the next solve starts from rest).
    """

    x: FloatArray
    tip_frame: FloatArray
    jacobian: FloatArray
    alpha_prev: FloatArray
    have: bool


class TubeLoopSolver:
    """Preallocated solver for a control loop; warm-starts from its previous call.

    Parameters
    ----------
    robot : TubeRobot
    tol : float
        Residual tolerance, rad.
    max_iter : int
        Newton iterations per call.

    Notes
    -----
    Each call reuses the previous tip frame, tube angles and (Broyden-updated)
    Jacobian, whose three tip-frame (ω) columns are first reset to their exact value at
    the new tip force from the force partials of the last :meth:`position_jacobian` (no
    pass; exact when unloaded: they depend strongly on the load, which a Broyden matrix
    follows slowly), and predicts the change of the unknowns from the change of the inputs (α
    exactly; β and the tip force from the partials of the last :meth:`position_jacobian`
    call, if any). If the warm start fails (the followed branch ended: a snap, or a large
    joint jump), the call falls back to a solve from rest, sets ``last_fell_back`` and
    runs the stability test on the new branch (``last_stable``). Warm-started calls, the
    first call and the first call after :meth:`reset` do not run it (see
    :meth:`check_stability`).

    At the last solution, :meth:`position_jacobian`, :meth:`sensitivity`,
    :meth:`stability` and :meth:`backbone` give what a controller or a simulated plant
    needs without a full :class:`TubeSolution`.
    """

    def __init__(self, robot: TubeRobot, *, tol: float = 1e-12, max_iter: int = 30) -> None:
        self.robot = robot
        self.tol = check_positive("tol", tol)
        self.max_iter = _check_max_iter(max_iter)
        self._pb = _Problem(robot)
        n = robot.n_tubes + 3
        N = robot.n_tubes
        self._x = np.zeros(n)
        self._RL0 = np.eye(3)
        self._J = np.zeros((n, n))
        self._have = False
        self._res = np.empty(n)
        self._tip = np.empty(K.TIP_WIDTH)
        self._zero = np.zeros(3)
        self._alpha_prev = np.zeros(N)
        self._group = np.zeros(N, dtype=np.int64)
        for k, grp in enumerate(robot.translation_groups):
            self._group[list(grp)] = k
        G = len(robot.translation_groups)
        #: β directions of the translation joints (N, G)
        self._bdir = _group_directions(robot)
        self._g0 = np.array([grp[0] for grp in robot.translation_groups], dtype=np.int64)
        # prediction of the unknowns from (β_groups, F): partials and the last inputs
        self._Pq = np.zeros((n, G + 3))
        self._q = np.zeros(G + 3)
        self._q_prev = np.zeros(G + 3)
        self._dq = np.zeros(G + 3)
        self._hist = np.zeros(n + N + G + 4)  # last prediction error (K.loop_step)
        # unknowns at the end of the last call: the β/F prediction and the second-order
        # term belong to that state (not to one written into the solver from outside)
        self._x_ref = np.full(n, np.nan)
        #: True when the last call's warm start failed and it re-solved from rest.
        self.last_fell_back = False
        #: Stability verdict of the new branch after a fallback (None after the first call
        #: or reset(): call check_stability()); warm-started calls stay on the same branch.
        self.last_stable: bool | None = None
        self.last_status = -1
        self.last_iterations = 0
        self.last_passes = 0

    def reset(self) -> None:
        """Forget the warm-start state (the next call solves from rest)."""
        self._have = False
        self._Pq[:] = 0.0
        self._hist[-1] = 0.0

    def warm_start_from(self, other: TubeLoopSolver) -> None:
        """Take ``other``'s last solution as this solver's warm start (same robot).

        The next :meth:`solve` then starts from ``other``'s equilibrium branch, state and
        Jacobian, e.g. to solve at a target near ``other``'s joints without a solve from
        rest or a warm start from an old state.

        Raises
        ------
        ParameterError
            ``other`` has no solution or models another robot.
        """
        if not isinstance(other, TubeLoopSolver) or other.robot is not self.robot:
            raise ParameterError("other", "must be a TubeLoopSolver of the same robot")
        other._require("warm_start_from")
        self._x[:] = other._x
        self._RL0[:] = other._RL0
        self._J[:] = other._J
        self._alpha_prev[:] = other._alpha_prev
        self._Pq[:] = other._Pq
        self._q_prev[:] = other._q_prev
        self._hist[:] = other._hist
        self._x_ref[:] = other._x_ref
        self._have = True

    def snapshot(self) -> LoopSnapshot:
        """The warm-start state (unknowns, tip frame, Newton Jacobian, angle reference),
        copied, for :meth:`restore` on this solver or another one of the same robot.

        Unlike :meth:`warm_start_from` it does not carry the β/force prediction: a
        restored solver starts its next :meth:`solve` from the snapshot's state alone.
        """
        return LoopSnapshot(self._x.copy(), self._RL0.copy(), self._J.copy(),
                            self._alpha_prev.copy(), bool(self._have))

    def restore(self, snap: LoopSnapshot) -> None:
        """Make the next :meth:`solve` warm-start from ``snap`` (:meth:`snapshot`).

        Raises
        ------
        ParameterError
            ``snap`` has the wrong sizes (another robot).
        """
        if snap.x.shape != self._x.shape or snap.alpha_prev.shape != self._alpha_prev.shape:
            raise ParameterError("snap", "is a snapshot of a solver of another robot")
        self._x[:] = snap.x
        self._RL0[:] = snap.tip_frame
        self._J[:] = snap.jacobian
        self._alpha_prev[:] = snap.alpha_prev
        self._have = snap.have

    @property
    def tip_position_m(self) -> FloatArray:
        """Tip position of the last solution, shape (3,), m (a fresh array; kept by
        :meth:`reset`).

        Raises
        ------
        ParameterError
            Never solved.
        """
        if self.last_status == -1:
            raise ParameterError("tip_position_m", "call solve() first")
        return self._tip[K.TIP_P:K.TIP_P + 3].copy()

    @property
    def tube_angles_rad(self) -> FloatArray:
        """Angles ``θ_i`` at each tube's distal end at the current state, shape (N,), rad
        (a fresh array; the unknowns after the tip-frame rotation vector)."""
        return self._x[3:].copy()

    def is_solved_at(self, rotations_rad: ArrayLike, translations_m: ArrayLike) -> bool:
        """True when the last :meth:`solve` converged at exactly these joints with no tip
        force and the state has not been moved since (no :meth:`restore` or
        :meth:`warm_start_from`; :meth:`reset` keeps the last solution): the last tip
        is then ``FK(θ, 0)``.

        Parameters
        ----------
        rotations_rad, translations_m : array_like, shape (N,)
            Tube rotations (rad) and per-tube translations (m).
        """
        pb = self._pb
        return bool(self.last_status == 0
                    and np.array_equal(self._x, self._x_ref)
                    and np.array_equal(pb.alpha, rotations_rad)
                    and np.array_equal(pb.beta, translations_m) and not pb.F.any())

    def solve(self, rotations_rad: ArrayLike, translations_m: ArrayLike,
              tip_force_N: ArrayLike | None = None) -> FloatArray:
        """Solve at the given joints and tip force; return the tip position (3,), m.

        Parameters
        ----------
        rotations_rad : array_like, shape (N,), rad
        translations_m : array_like, shape (N,), m
        tip_force_N : array_like, shape (3,), N, optional (base frame)

        Returns
        -------
        ndarray, shape (3,), m
            Tip position (a fresh array).

        Raises
        ------
        ParameterError
            Bad shapes, non-finite values or joints outside the limits.
        ConvergenceError
            No equilibrium found even from rest.
        """
        pb = self._pb
        a = np.asarray(rotations_rad, dtype=np.float64)
        b = np.asarray(translations_m, dtype=np.float64)
        F = self._zero if tip_force_N is None else np.asarray(tip_force_N, dtype=np.float64)
        # lean checks on the hot path (compiled, they also copy the inputs); the full
        # ones (with messages) only on failure
        q = self._q
        if (a.shape != (pb.n,) or b.shape != (pb.n,) or F.shape != (3,)
                or not K.loop_inputs(a, b, F, pb.length, self._group, self._g0, 1e-12,
                                     pb.alpha, pb.beta, pb.F, q)):
            self.robot.check_joints(a, b)
            as_vector("tip_force_N", F, 3)
            pb.alpha[:] = a
            pb.beta[:] = b
            pb.F[:] = F
            G = self._g0.shape[0]
            q[:G] = b[self._g0]
            q[G:] = F
        st = -1
        if self._have:
            st, it, passes, pb.nseg = K.loop_step(
                self._x, self._RL0, self._J, True, pb.alpha, pb.beta, pb.F, pb.M, pb.kb,
                pb.kt, pb.length, pb.sec_a, pb.sec_b, pb.sec_u, pb.nsec, pb.lin_density,
                pb.f_dist, pb.gravity, pb.h, pb.seg_s, pb.seg_n, pb.seg_p, pb.seg_u, pb.seg_f,
                pb._no_ref, self.tol, self.max_iter, self._res, self._tip, self._alpha_prev,
                self._Pq, q, self._q_prev, self._x_ref, self._dq, self._hist)
        if st != K.STATUS_CONVERGED:
            pb.set(a, b, F, self._zero)
            x, RL0, st, it, passes, rn = _solve_cold(pb, self.tol, self.max_iter, self._J)
            self._Pq[:] = 0.0  # partials of another state (or branch)
            self._hist[-1] = 0.0
            if st != K.STATUS_CONVERGED:
                self._have = False
                raise ConvergenceError(f"tube solve failed: {_STATUS_TEXT[st]} "
                                       f"(residual {rn:.3g} rad)")
            self._x[:] = x
            self._RL0[:] = RL0
            self._alpha_prev[:] = a
            K.rebase(self._x, self._RL0)
            _, tip, _, _, _ = pb.run(self._x, self._RL0)
            self._tip[:] = tip
            # A failed warm start means the followed branch ended (a fold: the robot
            # snapped) or the joints jumped: check the new branch once (a few ms).
            self.last_fell_back = self._have
            self.last_stable = _stability(pb, self._x, self._RL0)[0] if self._have else None
            self._q_prev[:] = q
            self._x_ref[:] = self._x
        else:
            self.last_fell_back = False   # (loop_step updated _q_prev and _x_ref)
        self._have = True
        self.last_status = st
        self.last_iterations = it
        self.last_passes = passes
        return self._tip[K.TIP_P:K.TIP_P + 3].copy()

    def _require(self, name: str) -> None:
        if not self._have:
            raise ParameterError(name, "call solve() first")

    def position_jacobian(self) -> FloatArray:
        """Loaded tip-position Jacobian in the robot joints at the last solution.

        ``∂p_tip/∂θ`` with the tip force of the last :meth:`solve` held fixed (dead), by
        the implicit-function theorem ``J = Y_θ − Y_x R_x⁻¹ R_θ`` on forward differences
        of one integration pass per unknown tube angle and per translation joint, plus
        the three tip-force columns (they give the tip-frame columns without a pass and
        the next call's warm-start prediction): N + G + 4 passes on a grid
        ``SENSITIVITY_COARSENING`` times coarser. Accuracy: the coarse grid's
        discretisation, ~1e-5 of the largest entry against a 4x finer grid at fig5 states
        loaded with 0.3 N (measured, not a test); tested to 1e-6 against
        :attr:`TubeSolution.joint_jacobian` (same grid) and to 2e-6 against central
        differences of full solves at one lightly loaded state. No orientation rows, no
        moment or compliance columns (see :meth:`sensitivity`).

        The residual Jacobian ``R_x`` also replaces the solver's Broyden matrix, and the
        β and force partials are kept to predict the next warm start.

        Returns
        -------
        ndarray, shape (3, J)
            m/rad for the rotation joints, m/m for the translation joints (robot joint
            order, :attr:`TubeRobot.joint_names`).

        Raises
        ------
        ParameterError
            No solution yet.
        ConvergenceError
            Singular boundary-value Jacobian (no unique equilibrium nearby).
        """
        D, _ = self._position_derivatives("position_jacobian", with_compliance=False)
        return D

    def position_sensitivity(self) -> tuple[FloatArray, FloatArray]:
        """:meth:`position_jacobian` and the tip-position compliance to the tip force.

        The same N + G + 4 passes (the force columns are in them): the compliance is
        ``C = Y_F − Y_x R_x⁻¹ R_F`` (implicit-function theorem), the position-force block
        of :meth:`sensitivity`'s compliance. Same side effects as
        :meth:`position_jacobian`.

        Returns
        -------
        jacobian : ndarray, shape (3, J)
            m/rad, m/m (robot joint order).
        compliance : ndarray, shape (3, 3)
            ∂p_tip/∂F_tip, m/N, base frame.

        Raises
        ------
        ParameterError
            No solution yet.
        ConvergenceError
            Singular boundary-value Jacobian.
        """
        D, C = self._position_derivatives("position_sensitivity", with_compliance=True)
        assert C is not None
        return D, C

    def _position_derivatives(self, name: str, *, with_compliance: bool
                              ) -> tuple[FloatArray, FloatArray | None]:
        """The 3 x J position Jacobian and, if asked, the 3 x 3 position compliance by the
        implicit-function theorem on one set of partials; keeps the residual partials for
        the next warm start."""
        self._require(name)
        G = self._bdir.shape[1]
        Jx, Yx, Rq, Yq = _partials(self._pb, self._x, self._RL0, self._bdir, False)
        D = np.empty((3, self._pb.n + G))
        C = np.empty((3, 3)) if with_compliance else None
        ok = K.joint_position_jacobian(Jx, Yx, Rq, Yq, G, D)
        if ok and C is not None:
            ok = K.position_force_compliance(Jx, Yx, Rq, Yq, G, C)
        if not ok:
            raise ConvergenceError(f"{name}: singular residual Jacobian at the last solution")
        self._J[:] = Jx
        self._Pq[:] = Rq
        return D, C

    def sensitivity(self) -> tuple[FloatArray, FloatArray]:
        """Loaded Jacobian in the robot joints and tip compliance at the last solution.

        The implicit-function-theorem derivatives of :attr:`TubeSolution.joint_jacobian`
        and :attr:`TubeSolution.compliance` (N + G + 10 passes at most; G translation
        joints).

        Returns
        -------
        jacobian : ndarray, shape (6, J)
            Rows: tip position (m per rad or m per m), then the base-frame rotation
            vector of the tip frame (rad per ...).
        compliance : ndarray, shape (6, 6)
            ∂(tip position, tip rotation vector)/∂(tip force, tip moment): m/N, m/(N·m),
            rad/N, rad/(N·m), base frame.

        Raises
        ------
        ParameterError
            No solution yet.
        """
        self._require("sensitivity")
        return _sensitivity(self._pb, self._x, self._RL0, self._bdir)

    def stability(self) -> tuple[bool, float]:
        """Jacobi verdict and stability margin at the last solution.

        Returns
        -------
        stable : bool
            No conjugate point down to the actuators (:attr:`TubeSolution.stable`).
        margin : float
            Smallest conjugate-point determinant along s (1 at the tip, <= 0 unstable;
            −1 when the test gave no verdict).

        Raises
        ------
        ParameterError
            No solution yet.
        """
        self._require("stability")
        stable, margin, _, _ = _stability(self._pb, self._x, self._RL0)
        return bool(stable), float(margin) if np.isfinite(margin) else -1.0

    def check_stability(self) -> bool:
        """Jacobi test at the last solution (True = stable); costs N + 4 passes."""
        self._require("check_stability")
        return _stability(self._pb, self._x, self._RL0)[0]

    def backbone(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Backbone at the last solution, base first, no stability test (one stored pass;
        the arithmetic of :class:`TubeSolution`).

        Returns
        -------
        s : ndarray, shape (n,), m
            Arc length of the nodes.
        positions : ndarray, shape (n, 3), m
            r(s), base frame.
        rotations : ndarray, shape (n, 3, 3)
            Bishop frames (columns = body axes, base frame).

        Raises
        ------
        ParameterError
            No solution yet.
        """
        self._require("backbone")
        pb = self._pb
        _, _, node, nn, _ = pb.run(self._x, self._RL0, store=True)
        node = node[:nn][::-1]
        RL = np.empty((3, 3))
        K._rl(self._x, self._RL0, RL)
        G = node[:, K.NODE_G:K.NODE_G + 9].reshape(-1, 3, 3)
        R = np.einsum("ab,nbc->nac", RL, G)
        P = node[:, K.NODE_P:K.NODE_P + 3]
        pos = (P - P[0]) @ RL.T
        s = node[:, K.NODE_S].copy()
        return s, np.ascontiguousarray(pos), np.ascontiguousarray(R)

    def solution(self) -> TubeSolution:
        """Full :class:`TubeSolution` (backbone, stability) at the last solution."""
        self._require("solution")
        return _make_solution(self._pb, self._x.copy(), self._RL0.copy(), 0,
                              self.last_iterations, self.last_passes, 0.0)
