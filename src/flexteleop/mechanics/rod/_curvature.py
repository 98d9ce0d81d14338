"""Curvature û(s) of a rod from a measured backbone (the paper's shape sensor, Sec. IV-D).

Estimator (see docs/rod.md):

* **Positions only.** Local polynomial regression (a Savitzky–Golay filter on a
  non-uniform grid) of the sampled positions against arc length gives r, r', r'' at
  each output node; the tangent t = r'/|r'| and dt/ds = (r'' − (r''·t) t)/|r'|² follow.
  The body frame is the rotation-minimising (Bishop) frame started at the base frame and
  propagated with the double-reflection method (Wang et al. 2008, 4th order). Twist is
  not observable from positions, so u_z = 0; u_x = −(dt/ds)·e2, u_y = (dt/ds)·e1.
* **With frames.** u_{i+½} = log(R_iᵀ R_{i+1}) / Δs_i (body frame), then the same local
  regression (one degree lower) evaluated at the output nodes.

The regression operator depends only on the sample arc lengths and the output grid, so
:class:`CurvatureEstimator` precomputes it once for a fixed sensor layout; one estimate
is then a small matrix product plus an O(n) compiled frame propagation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from flexteleop._validation import check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import ParameterError, SensorError
from flexteleop.mechanics.rod._kernels import log_so3
from flexteleop.mechanics.rod._rod import MAX_NODES, Rod

__all__ = ["CurvatureEstimate", "CurvatureEstimator", "estimate_curvature"]


@short_repr
@dataclass(frozen=True, eq=False)
class CurvatureEstimate:
    """Curvature estimated from a measured shape.

    Attributes
    ----------
    s : ndarray, shape (m,), m
        Output nodes, uniform on [0, length] (arc length from the first sample).
    curvature : ndarray, shape (m, 3), 1/m
        Body-frame curvature u(s) at the nodes; usable as ``Rod.precurvature``.
    frames : ndarray, shape (m, 3, 3)
        Body frames at the nodes (Bishop frames if no rotations were measured).
    positions : ndarray, shape (m, 3), m
        Smoothed backbone at the nodes.
    base_rotation : ndarray, shape (3, 3)
        Frame at s = 0 (the Bishop frame's start, or the measured one).
    length : float
        Estimated arc length, m.
    window : float
        Half-width of the regression window, m.
    method : str
        ``"positions"`` or ``"frames"``.
    """

    s: FloatArray
    curvature: FloatArray
    frames: FloatArray
    positions: FloatArray
    base_rotation: FloatArray
    length: float
    window: float
    method: str

    def to_rod(self, stiffness: ArrayLike) -> Rod:
        """A :class:`Rod` with this curvature as precurvature (stiffness (3,), N·m²)."""
        return Rod(self.length, np.asarray(stiffness, dtype=float), self.curvature, len(self.s))


def _banded(
    D: FloatArray,
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray]:
    """Row bands [lo, hi) and packed weights (r, m, width) of operators D (r, m, N)."""
    nz = np.any(D != 0.0, axis=0)
    m = D.shape[1]
    lo = np.array([np.argmax(nz[k]) for k in range(m)], dtype=np.int64)
    hi = np.array([D.shape[2] - np.argmax(nz[k][::-1]) for k in range(m)], dtype=np.int64)
    width = int(np.max(hi - lo))
    W = np.zeros((D.shape[0], m, width))
    for k in range(m):
        W[:, k, : hi[k] - lo[k]] = D[:, k, lo[k]: hi[k]]
    return lo, hi, W


def _lp_operators(
    s: FloatArray, targets: FloatArray, window: float, degree: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Local polynomial regression operators: value, 1st and 2nd derivative at targets.

    Returns three (m, N) matrices D0, D1, D2 such that D_k @ y is the k-th derivative of
    the degree-``degree`` least-squares polynomial fitted to the samples within
    ``window`` of each target (window shifted inside the data near the ends, and
    widened if it holds fewer than degree + 2 samples).
    """
    N = s.size
    m = targets.size
    D = np.zeros((3, m, N))
    need = degree + 2
    lo_s, hi_s = s[0], s[-1]
    for k, x in enumerate(targets):
        a, b = x - window, x + window
        if a < lo_s:
            a, b = lo_s, min(hi_s, lo_s + 2 * window)
        if b > hi_s:
            a, b = max(lo_s, hi_s - 2 * window), hi_s
        idx = np.nonzero((s >= a - 1e-12 * window) & (s <= b + 1e-12 * window))[0]
        if idx.size < need:
            order = np.argsort(np.abs(s - x), kind="stable")
            idx = np.sort(order[:need])
        scale = max(window, 1e-300)
        z = (s[idx] - x) / scale
        V = np.vander(z, degree + 1, increasing=True)
        pinv = np.linalg.pinv(V)  # (degree+1, len(idx)); rows = coefficients
        D[0, k, idx] = pinv[0]
        D[1, k, idx] = pinv[1] / scale
        if degree >= 2:
            D[2, k, idx] = 2.0 * pinv[2] / scale**2
    return D[0], D[1], D[2]


@njit(cache=True, error_model="numpy")
def _apply_banded(lo, hi, W, x, out):  # pragma: no cover - compiled
    """out[r, k, :] = Σ_i W[r, k, i − lo[k]] x[i, :] for i in [lo[k], hi[k]), r = 0, 1, 2.

    The three operators share their bands, so one sweep keeps nine independent sums.
    """
    m = lo.shape[0]
    for k in range(m):
        a0 = a1 = a2 = b0 = b1 = b2 = c0 = c1 = c2 = 0.0
        base = lo[k]
        for i in range(base, hi[k]):
            wa = W[0, k, i - base]
            wb = W[1, k, i - base]
            wc = W[2, k, i - base]
            x0 = x[i, 0]
            x1 = x[i, 1]
            x2 = x[i, 2]
            a0 += wa * x0
            a1 += wa * x1
            a2 += wa * x2
            b0 += wb * x0
            b1 += wb * x1
            b2 += wb * x2
            c0 += wc * x0
            c1 += wc * x1
            c2 += wc * x2
        out[0, k, 0] = a0
        out[0, k, 1] = a1
        out[0, k, 2] = a2
        out[1, k, 0] = b0
        out[1, k, 1] = b1
        out[1, k, 2] = b2
        out[2, k, 0] = c0
        out[2, k, 1] = c1
        out[2, k, 2] = c2


@njit(cache=True, error_model="numpy")
def _bishop_curvature(x, d1, d2, R_base, out_u, out_R):  # pragma: no cover - compiled
    """Body curvature in the rotation-minimising frame (double reflection, Wang 2008).

    x, d1, d2 : (m, 3) positions, first and second derivatives w.r.t. the parameter.
    R_base : (3, 3) base frame; its e3 is turned onto the first tangent by the minimal
    rotation. Writes out_u (m, 3) and out_R (m, 3, 3). Returns False on a degenerate
    tangent.
    """
    m = x.shape[0]
    # first tangent
    nrm = math.sqrt(d1[0, 0] ** 2 + d1[0, 1] ** 2 + d1[0, 2] ** 2)
    if not (nrm > 1e-12):
        return False
    t0x, t0y, t0z = d1[0, 0] / nrm, d1[0, 1] / nrm, d1[0, 2] / nrm
    # initial e1: minimal rotation taking R_base e3 onto t_0, applied to R_base e1
    b3x, b3y, b3z = R_base[0, 2], R_base[1, 2], R_base[2, 2]
    rx, ry, rz = R_base[0, 0], R_base[1, 0], R_base[2, 0]
    cth = b3x * t0x + b3y * t0y + b3z * t0z
    ax = b3y * t0z - b3z * t0y
    ay = b3z * t0x - b3x * t0z
    az = b3x * t0y - b3y * t0x
    if cth > -1.0 + 1e-12:
        # r + a×r + a×(a×r)/(1 + c), a = b3 × t0 (Rodrigues with sinθ·axis = a)
        cx = ay * rz - az * ry
        cy = az * rx - ax * rz
        cz = ax * ry - ay * rx
        ccx = ay * cz - az * cy
        ccy = az * cx - ax * cz
        ccz = ax * cy - ay * cx
        f = 1.0 / (1.0 + cth)
        rx += cx + f * ccx
        ry += cy + f * ccy
        rz += cz + f * ccz
    tpx, tpy, tpz = t0x, t0y, t0z
    for i in range(m):
        nrm = math.sqrt(d1[i, 0] ** 2 + d1[i, 1] ** 2 + d1[i, 2] ** 2)
        if not (1e-12 < nrm < math.inf):
            return False
        tx, ty, tz = d1[i, 0] / nrm, d1[i, 1] / nrm, d1[i, 2] / nrm
        dot = tx * d2[i, 0] + ty * d2[i, 1] + tz * d2[i, 2]
        n2 = nrm * nrm
        kx = (d2[i, 0] - dot * tx) / n2
        ky = (d2[i, 1] - dot * ty) / n2
        kz = (d2[i, 2] - dot * tz) / n2
        if i > 0:
            v1x = x[i, 0] - x[i - 1, 0]
            v1y = x[i, 1] - x[i - 1, 1]
            v1z = x[i, 2] - x[i - 1, 2]
            c1 = v1x * v1x + v1y * v1y + v1z * v1z
            if c1 > 0.0:
                g = (2.0 / c1) * (v1x * rx + v1y * ry + v1z * rz)
                rlx, rly, rlz = rx - g * v1x, ry - g * v1y, rz - g * v1z
                g = (2.0 / c1) * (v1x * tpx + v1y * tpy + v1z * tpz)
                tlx, tly, tlz = tpx - g * v1x, tpy - g * v1y, tpz - g * v1z
            else:
                rlx, rly, rlz = rx, ry, rz
                tlx, tly, tlz = tpx, tpy, tpz
            v2x, v2y, v2z = tx - tlx, ty - tly, tz - tlz
            c2 = v2x * v2x + v2y * v2y + v2z * v2z
            if c2 > 1e-300:
                g = (2.0 / c2) * (v2x * rlx + v2y * rly + v2z * rlz)
                rx, ry, rz = rlx - g * v2x, rly - g * v2y, rlz - g * v2z
            else:
                rx, ry, rz = rlx, rly, rlz
        # re-orthonormalise e1 against t (Gram–Schmidt), e2 = t × e1
        d = rx * tx + ry * ty + rz * tz
        e1x, e1y, e1z = rx - d * tx, ry - d * ty, rz - d * tz
        ne = math.sqrt(e1x * e1x + e1y * e1y + e1z * e1z)
        e1x /= ne
        e1y /= ne
        e1z /= ne
        rx, ry, rz = e1x, e1y, e1z
        e2x = ty * e1z - tz * e1y
        e2y = tz * e1x - tx * e1z
        e2z = tx * e1y - ty * e1x
        out_R[i, 0, 0] = e1x
        out_R[i, 1, 0] = e1y
        out_R[i, 2, 0] = e1z
        out_R[i, 0, 1] = e2x
        out_R[i, 1, 1] = e2y
        out_R[i, 2, 1] = e2z
        out_R[i, 0, 2] = tx
        out_R[i, 1, 2] = ty
        out_R[i, 2, 2] = tz
        # de3/ds = u_y e1 − u_x e2 (from dR/ds = R [u]×)
        out_u[i, 0] = -(kx * e2x + ky * e2y + kz * e2z)
        out_u[i, 1] = kx * e1x + ky * e1y + kz * e1z
        out_u[i, 2] = 0.0
        tpx, tpy, tpz = tx, ty, tz
        if not (abs(out_u[i, 0]) + abs(out_u[i, 1]) < math.inf):
            return False
    return True


@njit(cache=True, error_model="numpy")
def _frames_curvature(Rm, ds, M0, w, out_u):  # pragma: no cover - compiled
    """u = M0 · w with w_i = log(R_iᵀ R_{i+1}) / Δs_i (body frame), into out_u (m, 3).

    Rm (N, 3, 3) frames, ds (N−1,) Δs, M0 (m, N−1) regression operator, w (N−1, 3)
    scratch. Returns False if a frame or the result is not finite.
    """
    N = Rm.shape[0]
    rel = np.empty((3, 3))
    for i in range(N - 1):
        for r in range(3):
            for c in range(3):
                rel[r, c] = (Rm[i, 0, r] * Rm[i + 1, 0, c] + Rm[i, 1, r] * Rm[i + 1, 1, c]
                             + Rm[i, 2, r] * Rm[i + 1, 2, c])
                if not (abs(rel[r, c]) < math.inf):
                    return False
        wx, wy, wz = log_so3(rel)
        w[i, 0] = wx / ds[i]
        w[i, 1] = wy / ds[i]
        w[i, 2] = wz / ds[i]
    for k in range(M0.shape[0]):
        a0 = a1 = a2 = 0.0
        for i in range(N - 1):
            c = M0[k, i]
            a0 += c * w[i, 0]
            a1 += c * w[i, 1]
            a2 += c * w[i, 2]
        if not (abs(a0) + abs(a1) + abs(a2) < math.inf):
            return False
        out_u[k, 0] = a0
        out_u[k, 1] = a1
        out_u[k, 2] = a2
    return True


def _check_samples(positions: ArrayLike, min_points: int) -> FloatArray:
    try:
        x = np.asarray(positions, dtype=np.float64)
    except (TypeError, ValueError):
        raise SensorError("positions: not numeric") from None
    if x.ndim != 2 or x.shape[1] != 3:
        raise SensorError(f"positions: expected shape (N, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise SensorError("positions: contains NaN or inf")
    if x.shape[0] < min_points:
        raise SensorError(f"positions: need at least {min_points} samples, got {x.shape[0]}")
    return x


class CurvatureEstimator:
    """Precomputed curvature estimator for a fixed sensor layout (fast path).

    Parameters
    ----------
    s : array_like, shape (N,), m
        Arc lengths of the sensor samples (strictly increasing; the first is the base).
    n_nodes : int
        Number of output nodes (uniform on [s[0], s[-1]], re-based to start at 0).
    smoothing : float, optional
        Half-width of the regression window, m. Default: 10 % of the length, and at
        least enough for degree + 2 samples.
    degree : int
        Polynomial degree of the local fits (>= 2; default 4).
    base_rotation : array_like, shape (3, 3), optional
        Base frame (identity by default); positions-only estimates start their Bishop
        frame from it.

    Examples
    --------
    >>> s = np.linspace(0.0, 0.05, 40)
    >>> k = 20.0
    >>> xyz = np.stack([(1 - np.cos(k * s)) / k, 0 * s, np.sin(k * s) / k], axis=1)
    >>> est = CurvatureEstimator(s, n_nodes=30).estimate(xyz)
    >>> bool(np.allclose(est.curvature, [0.0, k, 0.0], atol=1e-3 * k))
    True
    """

    def __init__(
        self,
        s: ArrayLike,
        n_nodes: int | None = None,
        *,
        smoothing: float | None = None,
        degree: int = 4,
        base_rotation: ArrayLike | None = None,
    ) -> None:
        try:
            sv = np.asarray(s, dtype=np.float64)
        except (TypeError, ValueError):
            raise SensorError("s: not numeric") from None
        if sv.ndim != 1 or not np.all(np.isfinite(sv)):
            raise SensorError("s: must be a finite 1-D array of arc lengths")
        if int(degree) != degree or degree < 2:
            raise ParameterError("degree", f"must be an integer >= 2, got {degree!r}")
        self.degree = int(degree)
        if sv.size < self.degree + 2:
            raise SensorError(f"need at least {self.degree + 2} samples, got {sv.size}")
        if np.any(np.diff(sv) <= 0.0):
            raise SensorError("s: arc lengths must be strictly increasing")
        self.s_samples = sv
        self.length = float(sv[-1] - sv[0])
        if n_nodes is not None and (isinstance(n_nodes, bool) or int(n_nodes) != n_nodes):
            raise ParameterError("n_nodes", f"must be an integer, got {n_nodes!r}")
        m = sv.size if n_nodes is None else int(n_nodes)
        if not 2 <= m <= MAX_NODES:
            raise ParameterError("n_nodes", f"must be between 2 and {MAX_NODES}, got {m}")
        self.n_nodes = m
        self.s = np.linspace(0.0, self.length, m)
        if smoothing is None:
            spacing = self.length / (sv.size - 1)
            w = max(0.1 * self.length, 0.5 * (self.degree + 2) * spacing)
        else:
            w = check_positive("smoothing", smoothing)
        self.window = float(w)
        self._D0, self._D1, self._D2 = _lp_operators(sv, sv[0] + self.s, self.window, self.degree)
        self._lo, self._hi, self._W = _banded(np.stack([self._D0, self._D1, self._D2]))
        self._y = np.empty((3, m, 3))
        self._shape = (sv.size, 3)
        self._u = np.empty((m, 3))
        self._R = np.empty((m, 3, 3))
        # frames path: midpoints and one degree lower
        mids = 0.5 * (sv[1:] + sv[:-1])
        self._M0 = _lp_operators(mids, sv[0] + self.s, self.window, max(1, self.degree - 1))[0]
        self._ds = np.diff(sv)
        self._w = np.empty((sv.size - 1, 3))
        self._rshape = (sv.size, 3, 3)
        self.base_rotation = np.eye(3) if base_rotation is None else np.asarray(
            base_rotation, dtype=float)
        if self.base_rotation.shape != (3, 3) or not np.allclose(
            self.base_rotation.T @ self.base_rotation, np.eye(3), atol=1e-9
        ):
            raise ParameterError("base_rotation", "must be a 3x3 rotation matrix")

    def curvature(self, positions: FloatArray) -> FloatArray:
        """Fast path: positions-only curvature (m, 3), 1/m, into an internal buffer.

        ``positions`` must be a float64 (N, 3) array at the layout's arc lengths. Only
        finiteness is checked (SensorError); the returned array is overwritten by the
        next call (copy it to keep it).
        """
        if positions.shape != self._shape:
            raise SensorError(f"positions: expected shape {self._shape}, got {positions.shape}")
        y = self._y
        _apply_banded(self._lo, self._hi, self._W, positions, y)
        # every sample lies in some window, so NaN/inf in the input reaches the output
        if not _bishop_curvature(y[0], y[1], y[2], self.base_rotation, self._u, self._R):
            raise SensorError("positions: non-finite samples or degenerate shape")
        return self._u

    def curvature_from_frames(self, rotations: FloatArray) -> FloatArray:
        """Fast path: curvature (m, 3), 1/m, from measured frames, into an internal buffer.

        The same estimate as :meth:`estimate` with ``rotations`` (``u_{i+½} =
        log(R_iᵀ R_{i+1}) / Δs``, then the local regression), without the checks, the
        node frames and the smoothed positions. ``rotations`` must be a float64
        (N, 3, 3) array at the layout's arc lengths; only finiteness is checked
        (SensorError). The returned array is overwritten by the next fast-path call.
        """
        if type(rotations) is not np.ndarray or rotations.dtype != np.float64:
            rotations = np.asarray(rotations, dtype=np.float64)
        if rotations.shape != self._rshape:
            raise SensorError(f"rotations: expected shape {self._rshape}, got {rotations.shape}")
        if not _frames_curvature(rotations, self._ds, self._M0, self._w, self._u):
            raise SensorError("rotations: contains NaN or inf")
        return self._u

    def curvature_noise_std(self, sigma: float) -> FloatArray:
        """Predicted std of each bending component u_x, u_y per node, 1/m, shape (m,).

        First-order propagation of i.i.d. position noise of std ``sigma`` (m, per
        coordinate) through the positions-only estimator: δu ≈ (δr'')⊥ / |r'|² with
        |r'| ≈ 1, so std = sigma · ‖row of the second-derivative operator‖₂.
        """
        return float(sigma) * np.linalg.norm(self._D2, axis=1)

    def estimate(
        self, positions: ArrayLike, rotations: ArrayLike | None = None
    ) -> CurvatureEstimate:
        """Estimate u(s) from positions (N, 3), m, and optional frames (N, 3, 3).

        Raises
        ------
        SensorError
            Wrong shape, NaN/inf, or a degenerate (zero-tangent) shape.
        """
        x = _check_samples(positions, self.degree + 2)
        if x.shape[0] != self.s_samples.size:
            raise SensorError(
                f"positions: expected {self.s_samples.size} samples, got {x.shape[0]}")
        xs = self._D0 @ x
        m = self.n_nodes
        u = np.empty((m, 3))
        R = np.empty((m, 3, 3))
        if rotations is None:
            ok = _bishop_curvature(xs, self._D1 @ x, self._D2 @ x, self.base_rotation, u, R)
            if not ok:
                raise SensorError("positions: degenerate shape (zero tangent)")
            return CurvatureEstimate(self.s, u, R, xs, R[0].copy(), self.length, self.window,
                                     "positions")
        try:
            Rm = np.asarray(rotations, dtype=np.float64)
        except (TypeError, ValueError):
            raise SensorError("rotations: not numeric") from None
        if Rm.shape != (x.shape[0], 3, 3):
            raise SensorError(f"rotations: expected shape ({x.shape[0]}, 3, 3), got {Rm.shape}")
        if not np.all(np.isfinite(Rm)):
            raise SensorError("rotations: contains NaN or inf")
        ds = np.diff(self.s_samples)
        w = np.empty((x.shape[0] - 1, 3))
        for i in range(x.shape[0] - 1):
            w[i] = np.asarray(log_so3(Rm[i].T @ Rm[i + 1])) / ds[i]
        u[:] = self._M0 @ w
        # frames at the nodes: nearest measured frame advanced by the estimated curvature
        from flexteleop.mechanics.rod._kernels import _apply_rot

        idx = np.clip(np.searchsorted(self.s_samples - self.s_samples[0], self.s), 0,
                      x.shape[0] - 1)
        for k in range(m):
            i = idx[k]
            ds_k = self.s[k] - (self.s_samples[i] - self.s_samples[0])
            wx, wy, wz = ds_k * u[k]
            _apply_rot(np.ascontiguousarray(Rm[i]), wx, wy, wz, R[k])
        return CurvatureEstimate(self.s, u, R, xs, Rm[0].copy(), self.length, self.window,
                                 "frames")


def estimate_curvature(
    positions: ArrayLike,
    rotations: ArrayLike | None = None,
    *,
    s: ArrayLike | None = None,
    smoothing: float | None = None,
    n_nodes: int | None = None,
    degree: int = 4,
    base_rotation: ArrayLike | None = None,
) -> CurvatureEstimate:
    """Estimate the body-frame curvature u(s) of a measured backbone.

    Parameters
    ----------
    positions : array_like, shape (N, 3), m
        Sampled backbone, base first.
    rotations : array_like, shape (N, 3, 3), optional
        Measured frames at the samples (columns = body axes). Without them the twist is
        unobservable and the rotation-minimising frame is used (u_z = 0).
    s : array_like, shape (N,), m, optional
        Arc length of each sample. Default: chord length of the positions after one
        smoothing pass (noise would otherwise lengthen the curve).
    smoothing : float, optional
        Half-width of the local regression window, m (default 10 % of the length).
    n_nodes : int, optional
        Number of uniform output nodes (default N).
    degree : int
        Local polynomial degree (default 4).
    base_rotation : array_like, shape (3, 3), optional
        Base frame used to start the rotation-minimising frame (identity).

    Returns
    -------
    CurvatureEstimate

    Raises
    ------
    SensorError
        Too few points, NaN/inf, bad shapes, non-increasing ``s``.

    Examples
    --------
    >>> th = np.linspace(0.0, 1.0, 50)
    >>> xyz = np.stack([0.05 * (1 - np.cos(th)), 0 * th, 0.05 * np.sin(th)], axis=1)
    >>> est = estimate_curvature(xyz)
    >>> bool(np.allclose(est.curvature[:, 1], 20.0, rtol=1e-3))
    True
    """
    x = _check_samples(positions, max(5, int(degree) + 2) if isinstance(degree, int) else 5)
    if s is None:
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
        if np.any(np.diff(chord) <= 0.0):
            raise SensorError("positions: repeated samples (zero spacing)")
        # one refinement: chord length of the smoothed curve
        est0 = CurvatureEstimator(chord, x.shape[0], smoothing=smoothing, degree=degree)
        xs0 = est0._D0 @ x
        # the smoothed curve sits on a uniform grid; map back to the samples by the
        # fraction of length so the refined chord length stays increasing
        seg = np.linalg.norm(np.diff(xs0, axis=0), axis=1)
        scale = seg.sum() / chord[-1] if chord[-1] > 0 else 1.0
        sv = chord * scale
    else:
        sv = np.asarray(s, dtype=float)
        if sv.shape != (x.shape[0],):
            raise SensorError(f"s: expected shape ({x.shape[0]},), got {sv.shape}")
    est = CurvatureEstimator(sv, n_nodes, smoothing=smoothing, degree=degree,
                             base_rotation=base_rotation)
    return est.estimate(x, rotations)
