"""Solving the loaded rod: exact (Newton on the tip frame) and the paper's one pass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_finite_array, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import ConvergenceError, ParameterError, UnknownNameError
from flexteleop.mechanics._aliases import deprecated_aliases
from flexteleop.mechanics.rod import _kernels as K
from flexteleop.mechanics.rod._rod import Rod

__all__ = [
    "INTEGRATOR_ORDER",
    "OnePassComparison",
    "RodSolution",
    "RodSolver",
    "compare_one_pass",
    "solve_rod",
]

INTEGRATOR_ORDER = K.INTEGRATOR_ORDER

Method = Literal["exact", "one_pass"]
_METHODS = ("exact", "one_pass")
_STATUS_TEXT = {
    K.STATUS_CONVERGED: "converged",
    K.STATUS_MAX_ITER: "Newton iteration on the tip frame did not converge within max_iter",
    K.STATUS_NONFINITE: "the state became non-finite (tip_force/tip_moment/"
    "distributed_force far too large for the rod?)",
    K.STATUS_UNDER_RESOLVED: "under-resolved: an element rotates by more than "
    f"{K.MAX_ROTATION_PER_ELEMENT} rad; increase n_nodes",
    K.STATUS_SINGULAR: "singular Jacobian in the Newton iteration",
    K.STATUS_BRANCH_LOST: "the load continuation could not follow the equilibrium branch of "
    "the unloaded shape (a limit point: the rod snaps, or a bifurcation)",
    K.STATUS_JUMPED: "the warm-started Newton iteration moved the tip frame by more than "
    f"{K.WARM_MAX_CORRECTION} rad or the shape by more than {K.CONTINUATION_SHAPE_STEP} rad "
    "(possible jump to another equilibrium)",
    K.STATUS_BAD_INPUT: "invalid input",
}

#: Values of :attr:`RodSolution.status`.
STATUSES = ("converged", "approximate", "unstable", "not_unique", "failed")

#: Eigenphase distance from π (rad) below which the stability verdict is "critical":
#: the base is (numerically) at a conjugate point, i.e. the load is a critical load.
STABILITY_MARGIN = 1e-6


@deprecated_aliases(
    s="s_m", positions="positions_m", internal_force="internal_force_N",
    internal_moment="internal_moment_Nm", curvature="curvature_per_m", residual="residual_rad",
    max_rotation_per_element="max_rotation_per_element_rad", tip_position="tip_position_m",
    internal_force_body="internal_force_body_N", internal_moment_body="internal_moment_body_Nm")
@short_repr
@dataclass(frozen=True, eq=False)
class RodSolution:
    """Shape and internal loads of a solved rod.

    Attributes
    ----------
    s_m : ndarray, shape (n,), m
        Node arc lengths (0 = base, L = tip).
    positions_m : ndarray, shape (n, 3), m
        Backbone r(s) in the base frame.
    rotations : ndarray, shape (n, 3, 3), dimensionless
        Frames R(s) (orthonormal, no unit); columns are the body axes in base
        coordinates.
    internal_force_N : ndarray, shape (n, 3), N
        n(s) in the **base frame**: the force the distal part (σ > s) exerts on the
        proximal part. ``internal_force_N[-1]`` is the tip force applied by the
        environment (exactly, for the exact method).
    internal_moment_Nm : ndarray, shape (n, 3), N·m
        m(s) in the **base frame**, same sign convention; ``m = R K (u − û)`` (eq. 17).
    curvature_per_m : ndarray, shape (n, 3), 1/m
        u(s) in the body frame.
    iterations : int
        Newton iterations on the tip frame, all continuation steps together (0 for
        ``one_pass`` or a tip-frame load).
    converged : bool
        True if the returned shape is an equilibrium to within ``tol``: the tip-frame
        residual is below ``tol`` and nothing failed. False for a one pass under load (an
        approximation, see :attr:`status`), and for every failure.
    residual_rad : float
        Tip-frame inconsistency, rad: the angle between the tip frame in which the
        base-frame load was expressed and the tip frame of the computed shape. The
        one pass reports its own (non-zero under load) inconsistency here.
    method : str
        ``"exact"``, ``"one_pass"`` or ``"tip_frame"`` (load given in the tip frame).
    message : str
        Human-readable status.
    n_integrations : int
        Number of tip-to-base integrations used (work counter).
    max_rotation_per_element_rad : float
        Largest frame rotation across one element, rad (resolution diagnostic).
    status : str
        One of :data:`STATUSES`: ``"converged"`` (an equilibrium on the branch of the
        unloaded shape, stable where assessed), ``"approximate"`` (the one pass: not an
        equilibrium, its error is :attr:`residual`), ``"unstable"`` (an equilibrium that
        is not a local minimum of the energy: :attr:`stability_index` > 0),
        ``"not_unique"`` (at a critical load, or the branch crossed a bifurcation) or
        ``"failed"`` (``converged`` is False; see :attr:`message`).
    stable : bool or None
        Whether the equilibrium is a strict local minimum of the potential energy (no
        conjugate point on [0, L], see ``docs/rod.md``); None if not assessed (one pass,
        failed solves, a dead tip moment or a tip-frame load, which are not conservative,
        or ``check_stability=False``).
    stability_index : int or None
        Number of conjugate points in (0, L), with multiplicity: the number of independent
        shape perturbations that lower the energy (0 = stable). None if not assessed.
    n_continuation_steps : int
        Accepted load-continuation steps of the exact solve (1 = the full load at once).
    n_rejected_steps : int
        Continuation steps rejected by the branch check and retried shorter.
    n_bifurcations : int
        Sign changes of det J between accepted continuation steps (singular points
        crossed along the branch), each localised to 1e-3 of the load.
    bifurcation_load_fraction : float or None
        λ at the first of them (the load there is λ times the given load), else None.

    Notes
    -----
    The names without a unit (``s``, ``positions``, ``internal_force``,
    ``internal_moment``, ``curvature``, ``residual``, ``max_rotation_per_element``,
    ``tip_position``, ``internal_force_body``, ``internal_moment_body``) are deprecated
    read-only aliases of the fields and properties with a unit.
    """

    s_m: FloatArray
    positions_m: FloatArray
    rotations: FloatArray
    internal_force_N: FloatArray
    internal_moment_Nm: FloatArray
    curvature_per_m: FloatArray
    iterations: int
    converged: bool
    residual_rad: float
    method: str
    message: str
    n_integrations: int = 0
    max_rotation_per_element_rad: float = 0.0
    status: str = "converged"
    stable: bool | None = None
    stability_index: int | None = None
    n_continuation_steps: int = 0
    n_rejected_steps: int = 0
    n_bifurcations: int = 0
    bifurcation_load_fraction: float | None = None

    @property
    def tip_position_m(self) -> FloatArray:
        """r(L), shape (3,), m."""
        return self.positions_m[-1]

    @property
    def tip_rotation(self) -> FloatArray:
        """R(L), shape (3, 3)."""
        return self.rotations[-1]

    @property
    def n(self) -> FloatArray:
        """Alias of :attr:`internal_force_N` (base frame, N)."""
        return self.internal_force_N

    @property
    def m(self) -> FloatArray:
        """Alias of :attr:`internal_moment_Nm` (base frame, N·m)."""
        return self.internal_moment_Nm

    @property
    def u(self) -> FloatArray:
        """Alias of :attr:`curvature_per_m` (body frame, 1/m)."""
        return self.curvature_per_m

    @property
    def internal_force_body_N(self) -> FloatArray:
        """Rᵀ n, shape (n, 3), N (body frame, as in eq. 16)."""
        return np.einsum("nji,nj->ni", self.rotations, self.internal_force_N)

    @property
    def internal_moment_body_Nm(self) -> FloatArray:
        """Rᵀ m = K (u − û), shape (n, 3), N·m (body frame, eq. 17)."""
        return np.einsum("nji,nj->ni", self.rotations, self.internal_moment_Nm)


def _check_rotation(name: str, value: ArrayLike) -> FloatArray:
    r = as_finite_array(name, value, (3, 3))
    if np.max(np.abs(r.T @ r - np.eye(3))) > 1e-9 or np.linalg.det(r) < 0:
        raise ParameterError(name, "must be a rotation matrix (orthonormal, det = +1)")
    return np.ascontiguousarray(r)


def _distributed(rod: Rod, value: ArrayLike | None) -> tuple[FloatArray, bool]:
    if value is None:
        return np.zeros((1, 3, 3)), False
    f = as_finite_array("distributed_force", value)
    n = rod.n_nodes
    out = np.empty((n - 1, 3, 3))
    if f.shape == (3,):
        out[:] = f
    elif f.shape == (n, 3):
        K.refine_nodes(np.ascontiguousarray(f), out)
    else:
        raise ParameterError(
            "distributed_force", f"must have shape (3,) or (n_nodes, 3) = ({n}, 3), got {f.shape}"
        )
    return out, bool(np.any(f != 0.0))


class RodSolver:
    """Preallocated solver for one rod grid: the fast path of the 1 kHz controller.

    Holds the stiffness, the element precurvature samples, the unloaded tip frame and
    the output buffers, so that a solve costs one compiled call. Update the
    precurvature every tick with :meth:`set_precurvature` (node samples, e.g. from
    :func:`~flexteleop.mechanics.rod.estimate_curvature`).

    Parameters
    ----------
    rod : Rod
        Length, stiffness, initial precurvature and grid.
    base_position : array_like, shape (3,), m
    base_rotation : array_like, shape (3, 3)
    tol : float
        Tip-frame residual tolerance, rad. The default 1e-10 rad moves the tip by about
        1e-10 × (tip deflection), comparable to the O(h⁴) discretisation error at 100
        nodes for millimetre deflections; :func:`solve_rod` defaults to 1e-12.
    max_iter : int
        Newton iterations.
    warm_start : bool
        Start the Newton iteration from the tip frame extrapolated from the last two
        converged solves (from the previous one after the first), with the previous
        Jacobian, instead of from the unloaded shape: fewer passes when the load and
        shape change smoothly from tick to tick, as in a 1 kHz loop.

    Examples
    --------
    >>> rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 10.0, 0.0], n_nodes=50)
    >>> solver = RodSolver(rod)
    >>> sol = solver.solve([0.0, 0.0, -0.01])
    >>> sol.converged, sol.positions_m.shape
    (True, (50, 3))
    """

    def __init__(
        self,
        rod: Rod,
        *,
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        base_rotation: ArrayLike | None = None,
        tol: float = 1e-10,
        max_iter: int = 50,
        warm_start: bool = False,
    ) -> None:
        if not isinstance(rod, Rod):
            raise ParameterError("rod", f"must be a Rod, got {type(rod).__name__}")
        self.rod = rod
        self.n = rod.n_nodes
        self.h = rod.element_length
        self.kinv = 1.0 / np.asarray(rod.stiffness, dtype=float)
        self.p0 = np.ascontiguousarray(as_finite_array("base_position", base_position, (3,)))
        self.R0 = _check_rotation(
            "base_rotation", np.eye(3) if base_rotation is None else base_rotation)
        self.tol = check_positive("tol", tol)
        self.max_iter = _check_max_iter(max_iter)
        self.warm_start = bool(warm_start)
        self._info = np.zeros(K.INFO_SIZE)
        self._u_prev = np.zeros((self.n, 3))  # curvature of the last exact solution, 1/m
        self._uf = rod.element_precurvature()
        self._ff = np.zeros((1, 3, 3))
        # packed small arrays and warm-start state, rows as in K.solver_solve: F, M, p0,
        # kinv, R0 (3 rows), RL (3 rows), J (3 rows), previous tip frames (2 × 3 rows),
        # unloaded tip frame (3 rows), (h, tol, max_iter), (warm_start, n_prev, have_J),
        # (unloaded frame valid, -, -)
        self._vec = np.zeros((K.SOLVER_STATE_ROWS, 3))
        self._vec[2] = self.p0
        self._vec[3] = self.kinv
        self._vec[4:7] = self.R0
        self._vec[22] = (self.h, self.tol, self.max_iter)
        self._vec[23, 0] = float(self.warm_start)
        self._RL0 = self._vec[19:22]
        K.unloaded_tip_frame(self._uf, self.h, self.n, self.R0, self._RL0)
        self._vec[24, 0] = 1.0
        self._vec[13:16] = self._RL0
        self._vec[16:19] = self._RL0
        self._zero = np.zeros(3)
        #: Packed per-node output (n, 21), columns ``_kernels.OUT_COLUMNS``.
        self.out = np.empty((self.n, 21))
        #: Views of :attr:`out`: frames (n,3,3), positions (n,3) m, [n | m] (n,6) N, N·m
        #: in the base frame, body curvature (n,3) 1/m. Overwritten by every solve.
        self.out_R = self.out[:, 0:9].reshape(self.n, 3, 3)
        self.out_p = self.out[:, 9:12]
        self.out_nm = self.out[:, 12:18]
        self.out_u = self.out[:, 18:21]

    def set_precurvature(self, u_nodes: ArrayLike, length: float | None = None) -> None:
        """Replace û by node samples, shape (n_nodes, 3), 1/m (body frame).

        ``length`` (m), if given, also changes the rod length (same number of nodes), e.g.
        the current extension of a tube pair measured by the shape sensor.
        """
        if length is not None:
            if not (type(length) is float and 0.0 < length < math.inf):
                length = check_positive("length", length)
            self.h = float(length) / (self.n - 1)
            self._vec[22, 0] = self.h
        if (type(u_nodes) is np.ndarray and u_nodes.dtype == np.float64
                and u_nodes.shape == (self.n, 3)):
            # fast path: the compiled refinement checks finiteness itself
            if not K.refine_nodes_checked(u_nodes, self._uf):
                raise ParameterError("precurvature", "must contain only finite values")
        else:
            u = np.ascontiguousarray(as_finite_array("precurvature", u_nodes, (self.n, 3)))
            K.refine_nodes(u, self._uf)
        self._vec[24, 0] = 0.0  # the unloaded tip frame is recomputed when needed

    def _unloaded(self) -> FloatArray:
        if self._vec[24, 0] == 0.0:
            K.unloaded_tip_frame(self._uf, self.h, self.n, self.R0, self._RL0)
            self._vec[24, 0] = 1.0
        return self._RL0

    @property
    def unloaded_tip_rotation(self) -> FloatArray:
        """Tip frame of the unloaded rod, shape (3, 3) (the one-pass tip frame)."""
        return self._unloaded().copy()

    def solve_raw(
        self,
        tip_force: FloatArray,
        tip_moment: FloatArray | None = None,
        exact: bool = True,
    ) -> tuple[int, float, int, float, int]:
        """Solve into :attr:`out` (views ``out_R``, ``out_p``, ``out_nm``, ``out_u``); no checks.

        ``tip_force``/``tip_moment`` must be float64 (3,) arrays, base frame. Returns the
        kernel's ``(iterations, residual_rad, n_integrations, max_rot_rad, status)``.
        """
        return K.solver_solve(self._uf, self._vec, self.out, tip_force,  # type: ignore[no-any-return]
                              self._zero if tip_moment is None else tip_moment, exact,
                              self._info, self._u_prev)

    def tip_position(self, tip_force: ArrayLike, exact: bool = True) -> FloatArray:
        """Tip position (3,), m, for a base-frame tip force (3,), N; raises on failure.

        The hot path: the exact solve follows the branch of the unloaded shape (load
        continuation when cold, the warm start's jump check otherwise) but does not
        assess stability (use :meth:`solve` or :meth:`stability` for that).

        Raises
        ------
        ParameterError
            ``tip_force`` not three finite numbers.
        ConvergenceError
            The solve failed (the message says why).
        """
        f = np.asarray(tip_force, dtype=np.float64)
        if f.shape != (3,):
            raise ParameterError("tip_force", f"must have shape (3,), got {f.shape}")
        status = self.solve_raw(f, None, exact)[4]
        if status != K.STATUS_CONVERGED:
            # only now check what could have caused it (no cost on success)
            as_finite_array("tip_force", f, (3,))
            raise ConvergenceError(f"rod solve failed: {_STATUS_TEXT[status]}")
        return self.out_p[-1].copy()

    def unloaded_tip_position(self) -> FloatArray:
        """Tip position (3,), m, of the unloaded rod (u = û); overwrites :attr:`out`.

        The one pass at zero load (which equals the exact solve there), without first
        computing the unloaded tip frame: at zero load the pass does not depend on the
        tip-frame guess. Leaves the warm-start state alone.
        """
        out = K.solve_packed(self._uf, self._ff, self._vec, self.out, self._zero, self._zero,
                             self.R0, self.R0, False, self.h, False, K.MODE_ONE_PASS, self.tol,
                             0, False, self._info)
        if out[4] != K.STATUS_CONVERGED:
            raise ConvergenceError(f"rod solve failed: {_STATUS_TEXT[out[4]]}")
        return self.out_p[-1].copy()

    def solve(
        self,
        tip_force: ArrayLike,
        tip_moment: ArrayLike | None = None,
        *,
        method: Method = "exact",
        raise_on_failure: bool = True,
        check_stability: bool = True,
    ) -> RodSolution:
        """Checked solve returning a :class:`RodSolution` (see :func:`solve_rod`).

        ``check_stability`` runs the conjugate-point test on the result (:meth:`stability`;
        about the cost of three one-pass solves).
        """
        if method not in _METHODS:
            raise UnknownNameError("method", str(method), _METHODS)
        f = np.ascontiguousarray(as_finite_array("tip_force", tip_force, (3,)))
        m = None if tip_moment is None else np.ascontiguousarray(
            as_finite_array("tip_moment", tip_moment, (3,)))
        out = self.solve_raw(f, m, method == "exact")
        moment = m is not None and bool(np.any(m != 0.0))
        return _make_solution(self.rod, out, method, self.out.copy(), raise_on_failure,
                              self._info.copy(), self.tol, self._uf, self.kinv, self.h,
                              check_stability, moment)

    def stability(self) -> tuple[int | None, str]:
        """Conjugate-point test of the last solve in :attr:`out` (tip force only).

        Returns ``(stability_index, message)``: the number of conjugate points in
        (0, L) (0 = a stable equilibrium), or None with the reason if it cannot be
        assessed. Meaningful after an exact solve without a tip moment.
        """
        idx, msg, _ = _stability(self.out, self._uf, self.kinv, self.h, False)
        return idx, msg


def _check_max_iter(max_iter: object) -> int:
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)):
        raise ParameterError("max_iter", f"must be an integer >= 0, got {max_iter!r}")
    if int(max_iter) < 0:
        raise ParameterError("max_iter", f"must be an integer >= 0, got {max_iter}")
    return int(max_iter)


def _stability(
    packed: FloatArray,
    uf: FloatArray,
    kinv: FloatArray,
    h: float,
    moment: bool,
) -> tuple[int | None, str, bool]:
    """(stability index or None, message, critical) of a solved rod (docs/rod.md).

    The index is the number of conjugate points in (0, L): the Jacobi fields X (rotation
    perturbations started by a rotation of the free tip under the unchanged dead load)
    and their conjugate momenta P span a Lagrangian plane, and X(s) is singular exactly
    at a conjugate point. The eigenphases of U = (X + iP)(X − iP)⁻¹ (scaled P) start at 0
    at the tip and, because K > 0 (Legendre's condition), cross π only in one direction,
    so the number of crossings is (arg det U unwrapped along the rod − Σ eigenphases of
    U(0)) / 2π.
    """
    if moment:
        return None, "stability not assessed (a dead tip moment is not conservative)", False
    count, margin, max_dpsi, asym = K.stability_verdict(packed, uf, kinv, h)
    if not math.isfinite(count):
        return None, "stability not assessed (non-finite Jacobi fields)", False
    if max_dpsi > 1.0:
        return None, ("stability not assessed: the grid is too coarse for the Jacobi fields "
                      "(increase n_nodes)"), False
    if asym > 1e-6:
        return None, ("stability not assessed: the Jacobi fields lost their Lagrangian "
                      f"symmetry ({asym:.2g}); increase n_nodes"), False
    idx = int(round(count))
    if abs(count - idx) > 1e-3 or idx < 0:
        return None, f"stability not assessed (inconsistent phase count {count:.3g})", False
    critical = margin < STABILITY_MARGIN
    if critical:
        return idx, ("at a critical load: the base is at a conjugate point (det J ≈ 0), so "
                     "neighbouring equilibria exist and stability is undecided"), True
    if idx == 0:
        return 0, "stable (no conjugate point on [0, L])", False
    return idx, (f"UNSTABLE: {idx} conjugate point(s) in (0, L), i.e. {idx} independent "
                 "perturbations lower the energy; the branch from the unloaded shape has "
                 "passed a bifurcation, so stable equilibria of other shapes exist (e.g. a "
                 "rod compressed beyond its Euler load)"), False


def _make_solution(
    rod: Rod,
    out: tuple[int, float, int, float, int],
    method: str,
    packed: FloatArray,
    raise_on_failure: bool,
    info: FloatArray | None = None,
    tol: float = 0.0,
    uf: FloatArray | None = None,
    kinv: FloatArray | None = None,
    h: float = 0.0,
    check_stability: bool = False,
    moment: bool = False,
    stab: tuple[int | None, str, bool] | None = None,
) -> RodSolution:
    it, res, n_int, max_rot, code = out
    n = packed.shape[0]
    ok = code == K.STATUS_CONVERGED
    n_steps = n_rej = n_bif = 0
    if info is not None and method == "exact":
        n_steps, n_rej, n_bif = int(info[0]), int(info[1]), int(info[2])
    stable: bool | None = None
    index: int | None = None
    if not ok:
        status = "failed"
        msg = _STATUS_TEXT[code]
        if method == "exact":
            msg += f" after {it} Newton iterations (residual {res:.3g} rad)"
            if code == K.STATUS_BRANCH_LOST and info is not None:
                msg += f"; the branch was followed up to {info[3]:.4g} of the load"
                why = int(info[4])
                if why == -1:
                    msg += " (the shape kept jumping: a limit point or bifurcation)"
                elif why == -2:
                    msg += " (a sign change of det J could not be localised)"
                elif why in _STATUS_TEXT:
                    msg += f" (last step: {_STATUS_TEXT[why]})"
        if raise_on_failure:
            raise ConvergenceError(f"rod solve ({method}): {msg}")
        # Never hand out NaN: keep finite buffers, zero anything non-finite.
        packed[~np.isfinite(packed)] = 0.0
        if not np.isfinite(res):
            res = float("inf")
    elif method == "one_pass":
        ok = res <= tol
        status = "converged" if ok else "approximate"
        msg = ("one-pass approximation (paper Sec. IV-C): the load is expressed in the "
               f"unloaded (or given) tip frame, one integration; tip-frame residual "
               f"{res:.3g} rad, so this is not an equilibrium unless the load is zero")
    elif method == "tip_frame":
        status = "converged"
        msg = ("converged (load given in the tip frame: an initial value problem; stability "
               "not assessed, a follower load is not conservative)")
    else:
        status = "converged"
        how = (f"in {n_steps} continuation step(s) from the unloaded shape" if n_steps
               else "warm-started from the previous solution")
        msg = f"converged after {it} Newton iterations (residual {res:.3g} rad) {how}"
        if check_stability and uf is not None and kinv is not None:
            if stab is None:
                stab = _stability(packed, uf, kinv, h, moment)
            index, smsg, critical = stab
            msg += "; " + smsg
            if index is not None:
                stable = index == 0 and not critical
                if index > 0:
                    status = "unstable"
                elif critical or n_bif > 0:
                    status = "not_unique"
        if n_bif > 0 and status == "converged":
            status = "not_unique"
        if n_bif > 0 and info is not None:
            msg += (f"; det J changed sign {n_bif} time(s) along the branch, first at "
                    f"{info[5]:.4g} of the load (a bifurcation was crossed: the equilibrium "
                    "is not unique)")
        if not check_stability:
            msg += "; stability not assessed"
    return RodSolution(
        s_m=rod.s if h == 0.0 or abs(rod.length - h * (n - 1)) <= 1e-12 * rod.length
        else np.linspace(0.0, h * (n - 1), n),
        positions_m=packed[:, 9:12].copy(),
        rotations=packed[:, 0:9].reshape(n, 3, 3).copy(),
        internal_force_N=packed[:, 12:15].copy(),
        internal_moment_Nm=packed[:, 15:18].copy(),
        curvature_per_m=packed[:, 18:21].copy(), iterations=int(it), converged=ok,
        residual_rad=float(res), method=method, message=msg, n_integrations=int(n_int),
        max_rotation_per_element_rad=float(max_rot), status=status, stable=stable,
        stability_index=index, n_continuation_steps=n_steps, n_rejected_steps=n_rej,
        n_bifurcations=n_bif,
        bifurcation_load_fraction=float(info[5]) if (info is not None and n_bif > 0) else None,
    )


def solve_rod(
    rod: Rod,
    tip_force: ArrayLike,
    *,
    tip_moment: ArrayLike | None = None,
    distributed_force: ArrayLike | None = None,
    base_position: ArrayLike = (0.0, 0.0, 0.0),
    base_rotation: ArrayLike | None = None,
    force_frame: Literal["base", "tip"] = "base",
    method: Method = "exact",
    tol: float = 1e-12,
    max_iter: int = 50,
    tip_rotation_guess: ArrayLike | None = None,
    raise_on_failure: bool = True,
    check_stability: bool = True,
) -> RodSolution:
    """Static shape of a Cosserat rod under tip and distributed loads, eqs. (15)–(18).

    The rod is integrated from the tip to the base (Pai 2002; paper Sec. IV-C) with a
    fixed-step RKMK4 scheme on the node grid, and the tip-relative shape is concatenated
    with the base frame. A tip load given in the base frame needs the (unknown) tip
    frame (reading note 9):

    * ``method="exact"`` returns the equilibrium on the branch connected to the unloaded
      shape: the load is ramped from zero (adaptive continuation, secant predictor,
      each step checked to stay on the branch; the full load in one step when that
      passes the check) and the tip frame is iterated to consistency by Newton's method
      on SO(3) at each step (3 unknowns; Jacobian of the linearised rod equations,
      Broyden updates, backtracking). Its stability is then assessed by the
      conjugate-point test (``check_stability``), see :attr:`RodSolution.status`.
    * ``method="one_pass"`` is the paper's approximation: the load is expressed in the
      tip frame of the unloaded rod (or ``tip_rotation_guess``, e.g. the previous
      shape), one integration, no iteration.

    Parameters
    ----------
    rod : Rod
    tip_force : array_like, shape (3,), N
        Force the environment applies to the tip, eq. (18), in ``force_frame``.
    tip_moment : array_like, shape (3,), N·m, optional
        Moment applied to the tip, in ``force_frame``.
    distributed_force : array_like, shape (3,) or (n_nodes, 3), N/m, optional
        Force per unit length in the base frame (e.g. weight), dead load.
    base_position : array_like, shape (3,), m
    base_rotation : array_like, shape (3, 3), optional
        Base frame E0 of eq. (18); identity by default.
    force_frame : {"base", "tip"}
        Frame of ``tip_force``/``tip_moment``. ``"tip"`` makes it an initial value
        problem (no iteration); not combinable with ``distributed_force``.
    method : {"exact", "one_pass"}
    tol : float
        Tip-frame residual tolerance, rad.
    max_iter : int
        Newton iterations.
    tip_rotation_guess : array_like, shape (3, 3), optional
        The tip frame in which the one pass expresses the load (e.g. the previous
        shape's); only for ``method="one_pass"``.
    raise_on_failure : bool
        Raise :class:`~flexteleop.errors.ConvergenceError` on failure (default);
        otherwise return ``converged=False``, ``status="failed"`` with a message (finite
        arrays, no NaN).
    check_stability : bool
        Run the conjugate-point stability test on the exact solution (about the cost of
        three one-pass solves). An unstable equilibrium is returned with
        ``status="unstable"``, not raised.

    Returns
    -------
    RodSolution

    Raises
    ------
    ParameterError
        Non-finite or ill-shaped input (the message names the argument).
    ConvergenceError
        No convergence, non-finite state, under-resolved grid or a branch the
        continuation cannot follow (a limit point), if ``raise_on_failure``.

    Examples
    --------
    Small tip load on a straight cantilever: δ ≈ F L³ / (3 EI).

    >>> rod = Rod.straight(0.1, [1.0, 1.0, 1.0], n_nodes=21)
    >>> sol = solve_rod(rod, [1e-3, 0.0, 0.0])
    >>> bool(abs(sol.tip_position_m[0] - 1e-3 * 0.1**3 / 3) < 1e-9)
    True
    """
    if not isinstance(rod, Rod):
        raise ParameterError("rod", f"must be a Rod, got {type(rod).__name__}")
    if method not in _METHODS:
        raise UnknownNameError("method", str(method), _METHODS)
    if force_frame not in ("base", "tip"):
        raise UnknownNameError("force frame", str(force_frame), ("base", "tip"))
    F = np.ascontiguousarray(as_finite_array("tip_force", tip_force, (3,)))
    M = np.zeros(3) if tip_moment is None else np.ascontiguousarray(
        as_finite_array("tip_moment", tip_moment, (3,)))
    p0 = np.ascontiguousarray(as_finite_array("base_position", base_position, (3,)))
    R0 = _check_rotation("base_rotation", np.eye(3) if base_rotation is None else base_rotation)
    tol = check_positive("tol", tol)
    max_iter = _check_max_iter(max_iter)
    ff, has_f = _distributed(rod, distributed_force)
    n = rod.n_nodes
    h = rod.element_length
    uf = rod.element_precurvature()
    kinv = 1.0 / np.asarray(rod.stiffness, dtype=float)
    packed = np.empty((n, 21))
    info = np.zeros(K.INFO_SIZE)
    moment = bool(np.any(M != 0.0))
    if force_frame == "tip":
        if has_f:
            raise ParameterError(
                "force_frame", "'tip' cannot be combined with a base-frame distributed_force")
        if tip_rotation_guess is not None:
            raise ParameterError("tip_rotation_guess", "is not used with force_frame='tip'")
        # Tip frame = identity in the tip-relative integration: a pure initial value problem.
        out = K.solve_kernel(uf, kinv, h, n, F, M, ff, False, R0, p0, np.eye(3),
                             K.MODE_ONE_PASS, tol, 0, 1e-6, np.zeros((3, 3)), False, packed,
                             info)
        out = (0, 0.0, out[2], out[3], out[4])
        return _make_solution(rod, out, "tip_frame", packed, raise_on_failure, info, tol)
    exact = method == "exact"
    if tip_rotation_guess is None:
        guess = np.empty((3, 3))
        K.unloaded_tip_frame(uf, h, n, R0, guess)
    elif exact:
        raise ParameterError(
            "tip_rotation_guess", "is only used by method='one_pass' (the exact method "
            "follows the equilibrium branch from the unloaded shape)")
    else:
        guess = _check_rotation("tip_rotation_guess", tip_rotation_guess)
    out = K.solve_kernel(uf, kinv, h, n, F, M, ff, has_f, R0, p0, guess.copy(),
                         K.MODE_TRACE if exact else K.MODE_ONE_PASS, tol, max_iter, 1e-6,
                         np.zeros((3, 3)), False, packed, info)
    stab = None
    if exact and check_stability and out[4] == K.STATUS_CONVERGED:
        stab = _stability(packed, uf, kinv, h, moment)
        # Parity check of the branch: the index is 0 at zero load and changes only where
        # det J = 0, a simple crossing flipping the sign of det J; so an index whose parity
        # differs from the number of sign changes seen along the path means the
        # continuation stepped across to another branch (near a bifurcation). Retrace
        # with 4x finer shape steps.
        if stab[0] is not None and stab[0] % 2 != int(info[2]) % 2:
            packed2, info2 = np.empty_like(packed), np.zeros(K.INFO_SIZE)
            out2 = K.solve_kernel(uf, kinv, h, n, F, M, ff, has_f, R0, p0, guess.copy(),
                                  K.MODE_TRACE, tol, max_iter, 1e-6, np.zeros((3, 3)), False,
                                  packed2, info2, 0.25 * K.CONTINUATION_SHAPE_STEP)
            out = (out[0] + out2[0], out2[1], out[2] + out2[2], out2[3], out2[4])
            if out2[4] == K.STATUS_CONVERGED:
                packed, info = packed2, info2
                stab = _stability(packed, uf, kinv, h, moment)
            if stab[0] is not None and stab[0] % 2 != int(info[2]) % 2:
                stab = (stab[0], stab[1] + "; the continuation may have crossed to another "
                        "branch near a bifurcation (stability index and det J sign changes "
                        "disagree)", True)
    return _make_solution(rod, out, method, packed, raise_on_failure, info, tol, uf, kinv, h,
                          check_stability and exact, moment, stab)


@short_repr
@dataclass(frozen=True)
class OnePassComparison:
    """How far the paper's one-pass solution is from the exact one, per load magnitude.

    Attributes
    ----------
    force_magnitude : ndarray, shape (k,), N
    load_parameter : ndarray, shape (k,), 1
        |F| L² / K_bend (the elastica load parameter, with K_bend = min of K_x, K_y).
    tip_distance : ndarray, shape (k,), m
        |r_exact(L) − r_one_pass(L)|.
    tip_deflection : ndarray, shape (k,), m
        |r_exact(L) − r_unloaded(L)| (for scale).
    relative_error : ndarray, shape (k,), 1
        tip_distance / tip_deflection (0 where the deflection is 0).
    one_pass_residual : ndarray, shape (k,), rad
        Tip-frame inconsistency of the one pass.
    exact_iterations : ndarray, shape (k,), 1
    """

    force_magnitude: FloatArray
    load_parameter: FloatArray
    tip_distance: FloatArray
    tip_deflection: FloatArray
    relative_error: FloatArray
    one_pass_residual: FloatArray
    exact_iterations: FloatArray


def compare_one_pass(
    rod: Rod, direction: ArrayLike, magnitudes: ArrayLike, **kwargs: object
) -> OnePassComparison:
    """Exact vs one-pass tip positions for tip forces ``magnitude * direction``.

    Parameters
    ----------
    rod : Rod
    direction : array_like, shape (3,)
        Force direction in the base frame (normalised here).
    magnitudes : array_like, shape (k,), N
    **kwargs
        Passed to :func:`solve_rod` (e.g. ``base_rotation``).

    Examples
    --------
    >>> rod = Rod.straight(0.1, [1.0, 1.0, 1.0], n_nodes=31)
    >>> c = compare_one_pass(rod, [1.0, 0.0, 0.0], [0.0, 100.0])  # α = 0, 1
    >>> float(c.tip_distance[0]), bool(c.tip_distance[1] > 1e-3)
    (0.0, True)
    """
    d = as_finite_array("direction", direction, (3,))
    nd = float(np.linalg.norm(d))
    if nd == 0.0:
        raise ParameterError("direction", "must be non-zero")
    d = d / nd
    mags = as_finite_array("magnitudes", magnitudes, (None,))
    base = solve_rod(rod, np.zeros(3), method="one_pass", **kwargs)  # type: ignore[arg-type]
    kb = float(min(rod.stiffness[0], rod.stiffness[1]))
    dist, defl, rel, resid, its = [], [], [], [], []
    for fm in mags:
        ex = solve_rod(rod, fm * d, method="exact", **kwargs)  # type: ignore[arg-type]
        op = solve_rod(rod, fm * d, method="one_pass", **kwargs)  # type: ignore[arg-type]
        dd = float(np.linalg.norm(ex.tip_position_m - op.tip_position_m))
        df = float(np.linalg.norm(ex.tip_position_m - base.tip_position_m))
        dist.append(dd)
        defl.append(df)
        rel.append(dd / df if df > 0 else 0.0)
        resid.append(op.residual_rad)
        its.append(ex.iterations)
    return OnePassComparison(
        force_magnitude=mags, load_parameter=np.abs(mags) * rod.length**2 / kb,
        tip_distance=np.array(dist), tip_deflection=np.array(defl), relative_error=np.array(rel),
        one_pass_residual=np.array(resid), exact_iterations=np.array(its, dtype=float),
    )
