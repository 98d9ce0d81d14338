"""Llewellyn's absolute stability criterion and two-port passivity over frequency.

A linear two-port is *absolutely stable* (stable for every passive termination of both
ports) if and only if (Llewellyn 1952; Adams & Hannaford 1999 for haptics):

1. its immittance parameters have no poles in the closed right half-plane (here: the
   admittance ``Y``, so the teleoperator with both ports force-free must be stable,
   after removing the rigid translation mode, which ``Y`` does not see);
2. ``Re p11 ≥ 0`` and ``Re p22 ≥ 0`` for all ``ω``;
3. ``η(ω) = 2 Re p11 Re p22 / |p12 p21| − cos∠(p12 p21) ≥ 1`` for all ``ω``.

``η`` is the same for the ``z``, ``y``, ``h`` and ``g`` parameter sets; this module uses
the admittance ``Y`` of :mod:`~flexteleop.onedof.analysis.twoport`. Absolute stability is what
the paper's Sec. II-D means by "passive for a linear passive load": terminate one port
with any passive load and the other port is passive.

*Passivity* of the two-port itself is stronger: ``Y + Yᴴ ⪰ 0`` for all ``ω``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from flexteleop._validation import check_positive
from flexteleop.errors import ParameterError
from flexteleop.onedof.analysis.twoport import twoport_admittance
from flexteleop.onedof.linear import (
    Derivative,
    closed_loop_eigenvalues,
    is_stable,
)
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec

__all__ = [
    "ETA_CAP",
    "AbsoluteStabilityResult",
    "absolute_stability",
    "check_below_nyquist",
    "default_omega_range",
    "frequency_grid",
    "llewellyn",
    "llewellyn_margins",
    "open_port_stable",
    "violation_bands",
]

#: ``η`` is reported capped at this value (it is infinite for a unilateral two-port).
ETA_CAP = 1e12
#: Tolerance on ``η ≥ 1`` and on the real parts (relative), for rounding only.
ETA_TOL = 1e-9
#: ``η`` counts as resolved in double precision only where both ``|Re p_ii| / |p_ii|``
#: exceed this (a lightly damped port at high frequency has a real part at rounding level).
RESOLUTION = 1e-8


def llewellyn(P: NDArray[np.complex128]) -> tuple[NDArray[np.float64], ...]:
    """``Re p11``, ``Re p22`` and Llewellyn's ``η`` of immittance matrices.

    Parameters
    ----------
    P : ndarray, shape (..., 2, 2), complex
        Any immittance or hybrid matrix.

    Returns
    -------
    re_p11, re_p22, eta : ndarray, shape (...)
        ``η`` (dimensionless) is capped at :data:`ETA_CAP`.

    Examples
    --------
    A resistive T network (R1 = R2 = R3 = 1 Ω: z11 = z22 = 2, z12 = z21 = 1):

    >>> import numpy as np
    >>> _, _, eta = llewellyn(np.array([[2.0, 1.0], [1.0, 2.0]], dtype=complex))
    >>> float(eta)
    7.0
    """
    p11, p12, p21, p22 = P[..., 0, 0], P[..., 0, 1], P[..., 1, 0], P[..., 1, 1]
    prod = p12 * p21
    mag = np.abs(prod)
    num = 2.0 * p11.real * p22.real - prod.real
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(mag > 0.0, num / np.where(mag > 0.0, mag, 1.0), np.sign(num) * np.inf)
    return p11.real, p22.real, np.clip(np.nan_to_num(eta, nan=ETA_CAP), -ETA_CAP, ETA_CAP)


def eta_resolved(P: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Where ``η`` of ``P`` (shape (..., 2, 2)) is resolved: both ``|Re p_ii|/|p_ii|`` >
    :data:`RESOLUTION`."""
    p11, p22 = P[..., 0, 0], P[..., 1, 1]
    return (np.abs(p11.real) > RESOLUTION * np.abs(p11)) & (
        np.abs(p22.real) > RESOLUTION * np.abs(p22)
    )


def llewellyn_margins(P: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Three bounded margins whose signs are the three inequalities of the criterion.

    ``[Re p11/|p11|, Re p22/|p22|, (2 Re p11 Re p22 − Re p12p21 − |p12p21|) /
    (|p11||p22| + |p12p21|)]``; all ≥ 0 (up to rounding) iff conditions 2 and 3 hold.

    Parameters
    ----------
    P : ndarray, shape (..., 2, 2), complex

    Returns
    -------
    ndarray, shape (3, ...)
    """
    p11, p12, p21, p22 = P[..., 0, 0], P[..., 0, 1], P[..., 1, 0], P[..., 1, 1]
    prod = p12 * p21
    a11, a22, ap = np.abs(p11), np.abs(p22), np.abs(prod)
    tiny = 1e-300
    g1 = p11.real / (a11 + tiny)
    g2 = p22.real / (a22 + tiny)
    g3 = (2.0 * p11.real * p22.real - prod.real - ap) / (a11 * a22 + ap + tiny)
    return np.stack([g1, g2, g3]) + ETA_TOL


def default_omega_range(rate_hz: float | None) -> tuple[float, float]:
    """Default frequency range, rad/s: 1e-2 … 1e4, capped below Nyquist when digital."""
    hi = 1e4
    if rate_hz is not None:
        hi = min(hi, 0.98 * math.pi * rate_hz)
    return 1e-2, hi


def check_below_nyquist(name: str, omega_max: float, rate_hz: float | None) -> None:
    """Raise :class:`ParameterError` if ``omega_max`` (rad/s) reaches ``π·rate_hz``.

    The sampled-data frequency response of the digital controller is valid below the
    Nyquist frequency only; nothing is checked in continuous time (``rate_hz=None``).
    """
    if rate_hz is not None and omega_max >= math.pi * rate_hz:
        raise ParameterError(name, f"must stay below the Nyquist frequency "
                             f"{math.pi * rate_hz:g} rad/s of the digital controller")


def frequency_grid(omega_min: float, omega_max: float, n: int) -> NDArray[np.float64]:
    """Log-spaced grid, rad/s, with checks (``0 < omega_min < omega_max``, ``n ≥ 8``)."""
    lo = check_positive("omega_min", omega_min)
    hi = check_positive("omega_max", omega_max)
    if not lo < hi:
        raise ParameterError("omega_max", f"must exceed omega_min = {lo:g} rad/s, got {hi:g}")
    if int(n) < 8:
        raise ParameterError("n_omega", f"must be >= 8, got {n}")
    return np.logspace(math.log10(lo), math.log10(hi), int(n))


def violation_bands(
    margin: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    omega: NDArray[np.float64],
    *,
    refine: bool = True,
) -> tuple[list[tuple[float, float]], NDArray[np.float64], NDArray[np.float64]]:
    """Frequency bands where ``min_k margin_k(ω) < 0``, refined.

    Every interior local minimum of each margin on the grid is polished with a bounded
    scalar minimisation (so a narrow dip between two grid points is not missed); every
    band edge is then located with Brent's method on ``min_k margin_k``.

    Parameters
    ----------
    margin : callable
        ``ω (m,) -> margins (k, m)``.
    omega : ndarray, shape (n,)
        Log-spaced starting grid, rad/s.
    refine : bool
        Polish minima and edges (else: bands between grid points).

    Returns
    -------
    bands : list of (w_low, w_high), rad/s
        A band touching the grid's end starts or stops there.
    omega : ndarray, shape (n',)
        The grid with the added points, sorted.
    margins : ndarray, shape (k, n')
    """
    w = np.asarray(omega, dtype=np.float64)
    g = margin(w)
    if refine:
        extra: list[float] = []
        lw = np.log(w)
        for gk_index in range(g.shape[0]):
            gk = g[gk_index]
            for i in range(1, len(w) - 1):
                if gk[i] <= gk[i - 1] and gk[i] <= gk[i + 1] and gk[i] > 0.0:
                    res = scipy.optimize.minimize_scalar(
                        lambda x, k=gk_index: float(margin(np.array([math.exp(x)]))[k, 0]),
                        bounds=(lw[i - 1], lw[i + 1]),
                        method="bounded",
                        options={"xatol": 1e-6},
                    )
                    if res.fun < 0.0:
                        extra.append(math.exp(res.x))
        if extra:
            w = np.unique(np.concatenate([w, extra]))
            g = margin(w)
    worst = g.min(axis=0)
    fail = worst < 0.0
    bands: list[tuple[float, float]] = []

    def edge(i: int) -> float:
        # sign change of worst between w[i] and w[i+1]
        if not refine:
            return float(math.sqrt(w[i] * w[i + 1]))
        f = lambda x: float(margin(np.array([math.exp(x)])).min())  # noqa: E731
        return float(math.exp(scipy.optimize.brentq(f, math.log(w[i]), math.log(w[i + 1]),
                                                    xtol=1e-10)))

    i = 0
    n = len(w)
    while i < n:
        if not fail[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and fail[j + 1]:
            j += 1
        lo = float(w[0]) if i == 0 else edge(i - 1)
        hi = float(w[-1]) if j == n - 1 else edge(j)
        bands.append((lo, hi))
        i = j + 1
    return bands, w, g


def open_port_stable(
    params: TeleoperatorParams,
    *,
    controller: str = "proposed",
    rate_hz: float | None = None,
    delay_s: float = 0.0,
    derivative: Derivative = "exact",
    tau_d_s: float = 1e-3,
) -> bool:
    """Condition 1: the teleoperator with both ports force-free is stable.

    The rigid translation mode is removed first
    (:func:`~flexteleop.onedof.linear.translation_deflated`). In continuous time
    the delay is ignored here (the delay-free loop is checked): poles of a continuous
    loop with delay are not computed by this package.
    """
    ev, discrete = closed_loop_eigenvalues(
        params, controller=controller, rate_hz=rate_hz, delay_s=delay_s,
        derivative=derivative, tau_d_s=tau_d_s, deflate_translation=True)
    return bool(is_stable(ev, discrete))


@dataclass(frozen=True)
class AbsoluteStabilityResult:
    """Llewellyn's criterion for the teleoperator two-port.

    Attributes
    ----------
    omega_rad_s : ndarray, shape (n,)
        Frequency grid (log-spaced plus refinement points), rad/s.
    eta : ndarray, shape (n,)
        Llewellyn's ``η`` (dimensionless, capped at :data:`ETA_CAP`).
    y11, y22 : ndarray, shape (n,), complex
        Driving-point admittances, m/(N·s).
    re_y11, re_y22 : ndarray, shape (n,)
        ``Re y11`` and ``Re y22``, m/(N·s).
    violations : list of (w_low, w_high)
        Bands where condition 2 or 3 fails, rad/s.
    open_port_stable : bool
        Condition 1.
    absolutely_stable : bool
        All three conditions.
    passive : bool
        ``Y + Yᴴ ⪰ 0`` on the grid (two-port passivity).
    eta_resolved : ndarray of bool, shape (n,)
        Where ``η`` is resolved in double precision (see :data:`RESOLUTION`).
    min_eta : float
        Smallest resolved ``η`` on the grid (:data:`ETA_CAP` if none is resolved).
    omega_min_eta_rad_s : float
        Where it occurs, rad/s.
    controller : str
    rate_hz : float or None
    delay_s : float
    notes : list of str
    """

    omega_rad_s: NDArray[np.float64]
    eta: NDArray[np.float64]
    y11: NDArray[np.complex128]
    y22: NDArray[np.complex128]
    re_y11: NDArray[np.float64]
    re_y22: NDArray[np.float64]
    eta_resolved: NDArray[np.bool_]
    violations: list[tuple[float, float]]
    open_port_stable: bool
    absolutely_stable: bool
    passive: bool
    min_eta: float
    omega_min_eta_rad_s: float
    controller: str
    rate_hz: float | None
    delay_s: float
    notes: list[str] = field(default_factory=list)


def absolute_stability(
    spec: LoopSpec,
    *,
    omega_min: float | None = None,
    omega_max: float | None = None,
    n_omega: int = 600,
    refine: bool = True,
) -> AbsoluteStabilityResult:
    """Llewellyn's absolute stability criterion across frequency (module docstring).

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
    omega_min, omega_max : float, optional
        Frequency range, rad/s (default :func:`default_omega_range`).
    n_omega : int
        Points of the log-spaced starting grid.
    refine : bool
        Refine minima and band edges.

    Returns
    -------
    AbsoluteStabilityResult

    Examples
    --------
    >>> from flexteleop.onedof import LoopSpec
    >>> r = absolute_stability(LoopSpec(controller="conventional"), n_omega=100)
    >>> r.absolutely_stable
    True
    """
    params = LoopSpec.check(spec).params
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    lo, hi = default_omega_range(rate_hz)
    w0 = frequency_grid(omega_min or lo, omega_max or hi, n_omega)
    check_below_nyquist("omega_max", float(w0[-1]), rate_hz)

    def admittance(w: NDArray[np.float64]) -> NDArray[np.complex128]:
        return twoport_admittance(params, w, controller=controller, rate_hz=rate_hz,
                                  delay_s=delay_s, derivative=derivative, tau_d_s=tau_d_s)

    bands, w, _ = violation_bands(lambda x: llewellyn_margins(admittance(x)), w0,
                                  refine=refine)
    Y = admittance(w)
    re11, re22, eta = llewellyn(Y)
    herm = Y + np.conj(np.swapaxes(Y, -1, -2))
    passive = bool(np.all(np.linalg.eigvalsh(herm) >= -ETA_TOL * np.abs(herm).max(
        axis=(-2, -1))[:, None]))
    ops = open_port_stable(params, controller=controller, rate_hz=rate_hz, delay_s=delay_s,
                           derivative=derivative, tau_d_s=tau_d_s)
    notes = []
    if rate_hz is None and delay_s > 0.0:
        notes.append("open-port stability checked without the delay (continuous time)")
    if rate_hz is not None:
        notes.append("sampled-data approximation: D(e^jwT) with ZOH, aliasing neglected")
    if bands and bands[0][0] <= w[0]:
        notes.append(f"a violation band reaches the lowest frequency {w[0]:g} rad/s")
    resolved = eta_resolved(Y)
    if np.any(resolved):
        k = int(np.argmin(np.where(resolved, eta, np.inf)))
        min_eta, w_min = float(eta[k]), float(w[k])
    else:
        min_eta, w_min = ETA_CAP, float(w[0])
    return AbsoluteStabilityResult(
        omega_rad_s=w, eta=eta, y11=Y[:, 0, 0], y22=Y[:, 1, 1], re_y11=re11, re_y22=re22,
        eta_resolved=resolved,
        violations=bands,
        open_port_stable=ops, absolutely_stable=bool(ops and not bands), passive=passive,
        min_eta=min_eta, omega_min_eta_rad_s=w_min, controller=controller,
        rate_hz=rate_hz, delay_s=float(delay_s), notes=notes,
    )


def min_eta_batch(
    params: TeleoperatorParams,
    omega: ArrayLike,
    overrides: Mapping[str, ArrayLike],
    *,
    controller: str = "proposed",
    rate_hz: float | None = None,
    delay_s: float = 0.0,
    derivative: Derivative = "exact",
    tau_d_s: float = 1e-3,
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Minimum ``η`` over ``omega`` and conditions 2–3 on that grid, for many gain sets.

    Parameters
    ----------
    omega : array_like, shape (n,)
        Frequencies, rad/s.
    overrides : dict
        Parameter arrays (shape ``G``), see
        :func:`~flexteleop.onedof.linear.param_arrays`.

    Returns
    -------
    min_eta : ndarray, shape G
    ok : ndarray of bool, shape G
        Conditions 2 and 3 hold at every grid frequency.
    """
    Y = twoport_admittance(params, omega, controller=controller, rate_hz=rate_hz,
                           delay_s=delay_s, derivative=derivative, tau_d_s=tau_d_s,
                           overrides=overrides)
    _, _, eta = llewellyn(Y)
    ok = np.all(llewellyn_margins(Y) >= 0.0, axis=(0, -1))
    eta = np.where(eta_resolved(Y), eta, ETA_CAP)
    return eta.min(axis=-1), ok
