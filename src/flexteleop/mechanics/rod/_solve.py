"""Solving the loaded rod: exact (Newton on the tip frame) and the paper's one pass."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexteleop._validation import as_finite_array, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.errors import ConvergenceError, ParameterError, UnknownNameError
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
    K.STATUS_MAX_ITER: "Newton iteration on the tip frame did not converge",
    K.STATUS_NONFINITE: "the state became non-finite (load far too large for the rod?)",
    K.STATUS_UNDER_RESOLVED: "under-resolved: an element rotates by more than "
    f"{K.MAX_ROTATION_PER_ELEMENT} rad; increase n_nodes",
    K.STATUS_SINGULAR: "singular Jacobian in the Newton iteration",
}


@short_repr
@dataclass(frozen=True, eq=False)
class RodSolution:
    """Shape and internal loads of a solved rod.

    Attributes
    ----------
    s : ndarray, shape (n,), m
        Node arc lengths (0 = base, L = tip).
    positions : ndarray, shape (n, 3), m
        Backbone r(s) in the base frame.
    rotations : ndarray, shape (n, 3, 3)
        Frames R(s); columns are the body axes in base coordinates.
    internal_force : ndarray, shape (n, 3), N
        n(s) in the **base frame**: the force the distal part (σ > s) exerts on the
        proximal part. ``internal_force[-1]`` is the tip force applied by the
        environment (exactly, for the exact method).
    internal_moment : ndarray, shape (n, 3), N·m
        m(s) in the **base frame**, same sign convention; ``m = R K (u − û)`` (eq. 17).
    curvature : ndarray, shape (n, 3), 1/m
        u(s) in the body frame.
    iterations : int
        Newton iterations on the tip frame (0 for ``one_pass`` or a tip-frame load).
    converged : bool
        True if the residual is below ``tol`` (exact) or the pass completed (one_pass).
    residual : float
        Tip-frame inconsistency, rad: the angle between the tip frame in which the
        base-frame load was expressed and the tip frame of the computed shape. The
        one pass reports its own (non-zero under load) inconsistency here.
    method : str
        ``"exact"``, ``"one_pass"`` or ``"tip_frame"`` (load given in the tip frame).
    message : str
        Human-readable status.
    n_integrations : int
        Number of tip-to-base integrations used (work counter).
    max_rotation_per_element : float
        Largest frame rotation across one element, rad (resolution diagnostic).
    """

    s: NDArray[np.float64]
    positions: NDArray[np.float64]
    rotations: NDArray[np.float64]
    internal_force: NDArray[np.float64]
    internal_moment: NDArray[np.float64]
    curvature: NDArray[np.float64]
    iterations: int
    converged: bool
    residual: float
    method: str
    message: str
    n_integrations: int = 0
    max_rotation_per_element: float = 0.0

    @property
    def tip_position(self) -> NDArray[np.float64]:
        """r(L), shape (3,), m."""
        return self.positions[-1]

    @property
    def tip_rotation(self) -> NDArray[np.float64]:
        """R(L), shape (3, 3)."""
        return self.rotations[-1]

    @property
    def n(self) -> NDArray[np.float64]:
        """Alias of :attr:`internal_force` (base frame, N)."""
        return self.internal_force

    @property
    def m(self) -> NDArray[np.float64]:
        """Alias of :attr:`internal_moment` (base frame, N·m)."""
        return self.internal_moment

    @property
    def u(self) -> NDArray[np.float64]:
        """Alias of :attr:`curvature` (body frame, 1/m)."""
        return self.curvature

    @property
    def internal_force_body(self) -> NDArray[np.float64]:
        """Rᵀ n, shape (n, 3), N (body frame, as in eq. 16)."""
        return np.einsum("nji,nj->ni", self.rotations, self.internal_force)

    @property
    def internal_moment_body(self) -> NDArray[np.float64]:
        """Rᵀ m = K (u − û), shape (n, 3), N·m (body frame, eq. 17)."""
        return np.einsum("nji,nj->ni", self.rotations, self.internal_moment)


def _check_rotation(name: str, value: ArrayLike) -> NDArray[np.float64]:
    r = as_finite_array(name, value, (3, 3))
    if np.max(np.abs(r.T @ r - np.eye(3))) > 1e-9 or np.linalg.det(r) < 0:
        raise ParameterError(name, "must be a rotation matrix (orthonormal, det = +1)")
    return np.ascontiguousarray(r)


def _distributed(rod: Rod, value: ArrayLike | None) -> tuple[NDArray[np.float64], bool]:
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
    >>> sol.converged, sol.positions.shape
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
        self.rod = rod
        self.n = rod.n_nodes
        self.h = rod.element_length
        self.kinv = 1.0 / np.asarray(rod.stiffness, dtype=float)
        self.p0 = np.ascontiguousarray(as_finite_array("base_position", base_position, (3,)))
        self.R0 = _check_rotation(
            "base_rotation", np.eye(3) if base_rotation is None else base_rotation)
        self.tol = check_positive("tol", tol)
        self.max_iter = int(max_iter)
        self.warm_start = bool(warm_start)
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
            if not (0.0 < length < math.inf):
                raise ParameterError("length", f"must be finite and > 0 m, got {length}")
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

    def _unloaded(self) -> NDArray[np.float64]:
        if self._vec[24, 0] == 0.0:
            K.unloaded_tip_frame(self._uf, self.h, self.n, self.R0, self._RL0)
            self._vec[24, 0] = 1.0
        return self._RL0

    @property
    def unloaded_tip_rotation(self) -> NDArray[np.float64]:
        """Tip frame of the unloaded rod, shape (3, 3) (the one-pass tip frame)."""
        return self._unloaded().copy()

    def solve_raw(
        self,
        tip_force: NDArray[np.float64],
        tip_moment: NDArray[np.float64] | None = None,
        exact: bool = True,
    ) -> tuple[int, float, int, float, int]:
        """Solve into :attr:`out` (views ``out_R``, ``out_p``, ``out_nm``, ``out_u``); no checks.

        ``tip_force``/``tip_moment`` must be float64 (3,) arrays, base frame. Returns the
        kernel's ``(iterations, residual_rad, n_integrations, max_rot_rad, status)``.
        """
        return K.solver_solve(self._uf, self._vec, self.out, tip_force,  # type: ignore[no-any-return]
                              self._zero if tip_moment is None else tip_moment, exact)

    def tip_position(self, tip_force: ArrayLike, exact: bool = True) -> NDArray[np.float64]:
        """Tip position (3,), m, for a base-frame tip force (3,), N; raises on failure."""
        f = np.asarray(tip_force, dtype=np.float64)
        status = self.solve_raw(f, None, exact)[4]
        if status != K.STATUS_CONVERGED:
            raise ConvergenceError(f"rod solve failed: {_STATUS_TEXT[status]}")
        return self.out_p[-1].copy()

    def unloaded_tip_position(self) -> NDArray[np.float64]:
        """Tip position (3,), m, of the unloaded rod (u = û); overwrites :attr:`out`.

        The one pass at zero load (which equals the exact solve there), without first
        computing the unloaded tip frame: at zero load the pass does not depend on the
        tip-frame guess. Leaves the warm-start state alone.
        """
        out = K.solve_packed(self._uf, self._ff, self._vec, self.out, self._zero, self._zero,
                             self.R0, self.R0, False, self.h, False, False, self.tol, 0,
                             False)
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
    ) -> RodSolution:
        """Checked solve returning a :class:`RodSolution` (see :func:`solve_rod`)."""
        if method not in _METHODS:
            raise UnknownNameError("method", str(method), _METHODS)
        f = np.ascontiguousarray(as_finite_array("tip_force", tip_force, (3,)))
        m = None if tip_moment is None else np.ascontiguousarray(
            as_finite_array("tip_moment", tip_moment, (3,)))
        out = self.solve_raw(f, m, method == "exact")
        return _make_solution(self.rod, out, method, self.out.copy(), raise_on_failure)


def _make_solution(
    rod: Rod,
    out: tuple[int, float, int, float, int],
    method: str,
    packed: NDArray[np.float64],
    raise_on_failure: bool,
) -> RodSolution:
    it, res, n_int, max_rot, status = out
    n = packed.shape[0]
    ok = status == K.STATUS_CONVERGED
    msg = _STATUS_TEXT[status]
    if method == "exact":
        msg += f" after {it} Newton iterations (residual {res:.3g} rad)"
    if not ok:
        if raise_on_failure:
            raise ConvergenceError(f"rod solve ({method}): {msg}")
        # Never hand out NaN: keep finite buffers, zero anything non-finite.
        packed[~np.isfinite(packed)] = 0.0
        if not np.isfinite(res):
            res = float("inf")
    return RodSolution(
        s=rod.s, positions=packed[:, 9:12].copy(),
        rotations=packed[:, 0:9].reshape(n, 3, 3).copy(),
        internal_force=packed[:, 12:15].copy(), internal_moment=packed[:, 15:18].copy(),
        curvature=packed[:, 18:21].copy(), iterations=int(it), converged=ok,
        residual=float(res), method=method, message=msg, n_integrations=int(n_int),
        max_rotation_per_element=float(max_rot),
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
) -> RodSolution:
    """Static shape of a Cosserat rod under tip and distributed loads, eqs. (15)–(18).

    The rod is integrated from the tip to the base (Pai 2002; paper Sec. IV-C) with a
    fixed-step RKMK4 scheme on the node grid, and the tip-relative shape is concatenated
    with the base frame. A tip load given in the base frame needs the (unknown) tip
    frame (reading note 9):

    * ``method="exact"`` iterates the tip frame to consistency by Newton's method on
      SO(3) (3 unknowns; Jacobian of the linearised rod equations, Broyden updates,
      backtracking, load continuation for large loads). If that fails it retries with
      finer load continuation.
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
        Starting tip frame (exact) or the frame used by the one pass.
    raise_on_failure : bool
        Raise :class:`~flexteleop.errors.ConvergenceError` on failure (default);
        otherwise return ``converged=False`` with a message (finite arrays, no NaN).

    Returns
    -------
    RodSolution

    Raises
    ------
    ParameterError
        Non-finite or ill-shaped input.
    ConvergenceError
        No convergence, non-finite state or under-resolved grid (if ``raise_on_failure``).

    Examples
    --------
    Small tip load on a straight cantilever: δ ≈ F L³ / (3 EI).

    >>> rod = Rod.straight(0.1, [1.0, 1.0, 1.0], n_nodes=21)
    >>> sol = solve_rod(rod, [1e-3, 0.0, 0.0])
    >>> bool(abs(sol.tip_position[0] - 1e-3 * 0.1**3 / 3) < 1e-9)
    True
    """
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
    if int(max_iter) < 0:
        raise ParameterError("max_iter", "must be >= 0")
    ff, has_f = _distributed(rod, distributed_force)
    n = rod.n_nodes
    h = rod.element_length
    uf = rod.element_precurvature()
    kinv = 1.0 / np.asarray(rod.stiffness, dtype=float)
    packed = np.empty((n, 21))
    if force_frame == "tip":
        if has_f:
            raise ParameterError(
                "force_frame", "'tip' cannot be combined with a base-frame distributed_force")
        # Tip frame = identity in the tip-relative integration: a pure initial value problem.
        out = K.solve_kernel(uf, kinv, h, n, F, M, ff, False, R0, p0, np.eye(3), False, tol, 0,
                             1e-6, np.zeros((3, 3)), False, packed)
        out = (0, 0.0, out[2], out[3], out[4])
        return _make_solution(rod, out, "tip_frame", packed, raise_on_failure)
    if tip_rotation_guess is None:
        guess = np.empty((3, 3))
        K.unloaded_tip_frame(uf, h, n, R0, guess)
    else:
        guess = _check_rotation("tip_rotation_guess", tip_rotation_guess)
    exact = method == "exact"
    out = K.solve_kernel(uf, kinv, h, n, F, M, ff, has_f, R0, p0, guess.copy(), exact, tol,
                         int(max_iter), 1e-6, np.zeros((3, 3)), False, packed)
    if exact and out[4] in (K.STATUS_MAX_ITER, K.STATUS_SINGULAR):
        out = _continuation(uf, kinv, h, n, F, M, ff, has_f, R0, p0, guess, tol, int(max_iter),
                            packed, out)
    return _make_solution(rod, out, method, packed, raise_on_failure)


def _continuation(uf, kinv, h, n, F, M, ff, has_f, R0, p0, guess, tol, max_iter, packed,
                  first):  # type: ignore[no-untyped-def]
    """Load stepping from zero: each step starts from the previous tip frame."""
    total_int = first[2]
    total_it = first[0]
    for steps in (8, 64):
        g = guess.copy()
        ok = True
        out = first
        for alpha in np.linspace(0.0, 1.0, steps + 1)[1:]:
            out = K.solve_kernel(uf, kinv, h, n, alpha * F, alpha * M, alpha * ff if has_f else ff,
                                 has_f, R0, p0, g, True, tol, max_iter, 1e-6, np.zeros((3, 3)),
                                 False, packed)
            total_int += out[2]
            total_it += out[0]
            if out[4] != K.STATUS_CONVERGED:
                ok = False
                break
        if ok:
            return (total_it, out[1], total_int, out[3], out[4])
    return (total_it, out[1], total_int, out[3], out[4])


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

    force_magnitude: NDArray[np.float64]
    load_parameter: NDArray[np.float64]
    tip_distance: NDArray[np.float64]
    tip_deflection: NDArray[np.float64]
    relative_error: NDArray[np.float64]
    one_pass_residual: NDArray[np.float64]
    exact_iterations: NDArray[np.float64]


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
        dd = float(np.linalg.norm(ex.tip_position - op.tip_position))
        df = float(np.linalg.norm(ex.tip_position - base.tip_position))
        dist.append(dd)
        defl.append(df)
        rel.append(dd / df if df > 0 else 0.0)
        resid.append(op.residual)
        its.append(ex.iterations)
    return OnePassComparison(
        force_magnitude=mags, load_parameter=np.abs(mags) * rod.length**2 / kb,
        tip_distance=np.array(dist), tip_deflection=np.array(defl), relative_error=np.array(rel),
        one_pass_residual=np.array(resid), exact_iterations=np.array(its, dtype=float),
    )
