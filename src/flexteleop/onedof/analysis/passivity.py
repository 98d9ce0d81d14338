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

from flexteleop._validation import check_allocation, check_nonnegative, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import BoolArray, FloatArray
from flexteleop.errors import ParameterError
from flexteleop.onedof.analysis.twoport import twoport_admittance
from flexteleop.onedof.linear import (
    closed_loop_eigenvalues,
    is_stable,
)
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


def llewellyn(P: NDArray[np.complex128]) -> tuple[FloatArray, ...]:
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


def eta_resolved(P: NDArray[np.complex128]) -> BoolArray:
    """Where ``η`` of ``P`` (shape (..., 2, 2)) is resolved: both ``|Re p_ii|/|p_ii|`` >
    :data:`RESOLUTION`."""
    p11, p22 = P[..., 0, 0], P[..., 1, 1]
    return (np.abs(p11.real) > RESOLUTION * np.abs(p11)) & (
        np.abs(p22.real) > RESOLUTION * np.abs(p22)
    )


def llewellyn_margins(P: NDArray[np.complex128]) -> FloatArray:
    """Three bounded margins whose signs are the three inequalities of the criterion.

    ``[Re p11/|p11|, Re p22/|p22|, ≈ (η − 1)/(|η| + 1)]`` (the last computed as
    ``(n − |p12p21|)/(|n| + |p12p21| + 10⁻⁶ |p11||p22|)``,
    ``n = 2 Re p11 Re p22 − Re p12p21``, the floor keeping rounding in ``Re p_ii`` inside
    the tolerance); all ≥ 0
    (up to the tolerance :data:`ETA_TOL`) iff conditions 2 and 3 hold.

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
    # (η − 1)/(|η| + 1): the sign of η − 1, bounded, and a tolerance on it is a
    # tolerance on η itself (a normalisation by |p11||p22| would shrink it, and shift the
    # band edges, wherever |p12 p21| ≪ |p11 p22|)
    # floored at 1e-6 |p11||p22|, where rounding in Re p_ii (≈ eps |p_ii|) is far inside
    # the tolerance
    num = 2.0 * p11.real * p22.real - prod.real
    g3 = (num - ap) / (np.abs(num) + ap + 1e-6 * a11 * a22 + tiny)
    return np.stack([g1, g2, g3]) + ETA_TOL


def default_omega_range(rate_hz: float | None) -> tuple[float, float]:
    """Default frequency range, rad/s: 1e-2 … 1e4, capped below Nyquist when digital."""
    hi = 1e4
    if rate_hz is not None:
        hi = min(hi, 0.98 * math.pi * check_positive("rate_hz", rate_hz))
    return 1e-2, hi


def check_below_nyquist(name: str, omega_max: float, rate_hz: float | None) -> None:
    """Raise :class:`ParameterError` if ``omega_max`` (rad/s) reaches ``π·rate_hz``.

    The sampled-data frequency response of the digital controller is valid below the
    Nyquist frequency only; nothing is checked in continuous time (``rate_hz=None``).
    """
    if rate_hz is not None and omega_max >= math.pi * rate_hz:
        raise ParameterError(name, f"must stay below the Nyquist frequency "
                             f"{math.pi * rate_hz:g} rad/s of the digital controller")


def frequency_grid(omega_min: float, omega_max: float, n: int) -> FloatArray:
    """Log-spaced grid, rad/s, with checks (``0 < omega_min < omega_max``, ``n ≥ 8``)."""
    lo = check_positive("omega_min", omega_min)
    hi = check_positive("omega_max", omega_max)
    if not lo < hi:
        raise ParameterError("omega_max", f"must exceed omega_min = {lo:g} rad/s, got {hi:g}")
    if int(n) < 8:
        raise ParameterError("n_omega", f"must be >= 8, got {n}")
    check_allocation("n_omega", int(n), 64, hint="use fewer frequencies")
    return np.logspace(math.log10(lo), math.log10(hi), int(n))


def violation_bands(
    margin: Callable[[FloatArray], FloatArray],
    omega: FloatArray,
    *,
    refine: bool = True,
) -> tuple[list[tuple[float, float]], FloatArray, FloatArray]:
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
        f = lambda x: float(np.min(margin(np.array([math.exp(x)]))))  # noqa: E731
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
    spec: LoopSpec,
) -> bool:
    """Condition 1: the teleoperator with both ports force-free is stable.

    The rigid translation mode is removed first
    (:func:`~flexteleop.onedof.linear.translation_deflated`). In continuous time
    the delay is ignored here (the delay-free loop is checked): poles of a continuous
    loop with delay are not computed by this package.
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    ev, discrete = closed_loop_eigenvalues(spec, deflate_translation=True)
    return bool(is_stable(ev, discrete, period_s=_period(rate_hz)))


@short_repr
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
    verdict_range_rad_s : (float, float)
        The frequencies the verdict covers, rad/s: ``(0, inf)`` when it holds for all
        ``ω`` (``method="exact-asymptotes+grid"``), else the grid's ends.
    method : str
        ``"exact-asymptotes+grid"`` (continuous, no delay, operator-form controller: the
        exact polynomial signs of :mod:`._rational` outside their root bounds, the
        refined grid inside) or ``"grid"`` (digital, delayed or bridged: the grid only).
    eta_high_terms : tuple of (coef, power)
        ``η ≈ Σ coef·ω^power`` as ``ω → ∞`` (exact method only; empty otherwise).
    eta_minus_one_low : (coef, power) or None
        ``η − 1 ≈ coef·ω^power`` as ``ω → 0`` (exact method only).
    """

    omega_rad_s: FloatArray
    eta: FloatArray
    y11: NDArray[np.complex128]
    y22: NDArray[np.complex128]
    re_y11: FloatArray
    re_y22: FloatArray
    eta_resolved: BoolArray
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
    verdict_range_rad_s: tuple[float, float] = (0.0, math.inf)
    method: str = "grid"
    eta_high_terms: tuple[tuple[float, float], ...] = ()
    eta_minus_one_low: tuple[float, float] | None = None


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
    if int(n_omega) < 8:
        raise ParameterError("n_omega", f"must be >= 8, got {n_omega}")
    exact = None
    user_range = omega_min is not None or omega_max is not None
    if rate_hz is None and check_nonnegative("delay_s", delay_s) == 0.0 and not user_range:
        from flexteleop.onedof.analysis._rational import (
            asymptotic_verdict,
            dyn_polynomials,
            rational_twoport,
        )

        dyn = dyn_polynomials(params, controller, derivative, tau_d_s)
        if dyn is not None:
            exact = asymptotic_verdict(rational_twoport(dyn))
            # the grid covers every sign change of the sign polynomials (root bounds)
            lo = min(lo, 0.5 * exact.omega_lo)
            hi = max(hi, 2.0 * exact.omega_hi)
            n_omega = max(n_omega, int(math.ceil(100 * math.log10(hi / lo))))
    w0 = frequency_grid(omega_min or lo, omega_max or hi, n_omega)
    check_below_nyquist("omega_max", float(w0[-1]), rate_hz)

    def admittance(w: FloatArray) -> NDArray[np.complex128]:
        return twoport_admittance(spec, w)

    bands, w, _ = violation_bands(lambda x: llewellyn_margins(admittance(x)), w0,
                                  refine=refine)
    Y = admittance(w)
    re11, re22, eta = llewellyn(Y)
    herm = Y + np.conj(np.swapaxes(Y, -1, -2))
    passive = bool(np.all(np.linalg.eigvalsh(herm) >= -ETA_TOL * np.abs(herm).max(
        axis=(-2, -1))[:, None]))
    ops = open_port_stable(spec)
    notes = []
    if rate_hz is None and delay_s > 0.0:
        notes.append("open-port stability checked without the delay (continuous time)")
    if rate_hz is not None:
        notes.append("sampled-data approximation: D(e^jwT) with ZOH, aliasing neglected")
    if exact is not None:
        method = "exact-asymptotes+grid"
        verdict_range = (0.0, math.inf)
        bands = _with_asymptotes(bands, w, exact.low_ok, exact.high_ok, notes)
        notes.append(
            f"all frequencies: exact polynomial signs below {0.5 * exact.omega_lo:.4g} and "
            f"above {2.0 * exact.omega_hi:.4g} rad/s (Fujiwara root bounds), refined "
            "grid between")
        hi_txt = " + ".join(f"{c:.4g} w^{p:g}" for c, p in exact.eta_high)
        notes.append(f"eta -> {hi_txt} as w -> inf")
        if exact.eta_minus_one_low is not None:
            c, p_ = exact.eta_minus_one_low
            notes.append(f"eta - 1 -> {c:.4g} w^{p_:g} as w -> 0")
    else:
        method = "grid"
        verdict_range = (float(w[0]), float(w[-1]))
        notes.append(f"verdict on the grid {w[0]:.4g}..{w[-1]:.4g} rad/s only "
                     "(no exact asymptote for a digital, delayed or bridged controller, "
                     "or a user-given range)")
        if bands and bands[0][0] <= w[0]:
            notes.append(f"a violation band reaches the lowest frequency {w[0]:g} rad/s")
    resolved = eta_resolved(Y)
    if np.any(resolved):
        k = int(np.argmin(np.where(resolved, eta, np.inf)))
        min_eta, w_min = float(eta[k]), float(w[k])
    else:
        min_eta, w_min = ETA_CAP, float(w[0])
    if exact is not None and not exact.high_ok and exact.eta_high:
        # η keeps falling above the grid: report its limit
        lim = sum(c for c, p_ in exact.eta_high if p_ == 0.0)
        if any(p_ > 0.0 for _, p_ in exact.eta_high):
            lim = -math.inf
        if lim < min_eta:
            min_eta, w_min = float(max(lim, -ETA_CAP)), math.inf
    return AbsoluteStabilityResult(
        omega_rad_s=w, eta=eta, y11=Y[:, 0, 0], y22=Y[:, 1, 1], re_y11=re11, re_y22=re22,
        eta_resolved=resolved,
        violations=bands,
        open_port_stable=ops, absolutely_stable=bool(ops and not bands), passive=passive,
        min_eta=min_eta, omega_min_eta_rad_s=w_min, controller=controller,
        rate_hz=rate_hz, delay_s=float(delay_s), notes=notes,
        verdict_range_rad_s=verdict_range, method=method,
        eta_high_terms=() if exact is None else exact.eta_high,
        eta_minus_one_low=None if exact is None else exact.eta_minus_one_low,
    )


def _with_asymptotes(bands: list[tuple[float, float]], w: FloatArray, low_ok: bool,
                     high_ok: bool, notes: list[str]) -> list[tuple[float, float]]:
    """Extend the grid's bands to 0 / ∞ by the exact signs beyond the root bounds."""
    out = list(bands)
    lo_end, hi_end = float(w[0]), float(w[-1])
    if not low_ok:
        if out and out[0][0] <= lo_end:
            out[0] = (0.0, out[0][1])
        else:  # rounding hid it on the grid's first points: the exact sign decides
            out.insert(0, (0.0, lo_end))
            notes.append("low-frequency violation from the exact sign only (below grid "
                         "resolution)")
    elif out and out[0][0] <= lo_end:
        notes.append("the grid's lowest point fails by rounding; exact sign: holds below")
    if not high_ok:
        if out and out[-1][1] >= hi_end:
            out[-1] = (out[-1][0], math.inf)
        else:
            out.append((hi_end, math.inf))
            notes.append("high-frequency violation from the exact sign only (above grid "
                         "resolution)")
    elif out and out[-1][1] >= hi_end:
        notes.append("the grid's highest point fails by rounding; exact sign: holds above")
    return out


def min_eta_batch(
    spec: LoopSpec,
    omega: ArrayLike,
    overrides: Mapping[str, ArrayLike],
) -> tuple[FloatArray, BoolArray]:
    """Minimum ``η`` over ``omega`` and conditions 2–3 on that grid, for many gain sets.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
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
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    Y = twoport_admittance(spec, omega, overrides=overrides)
    _, _, eta = llewellyn(Y)
    ok = np.all(llewellyn_margins(Y) >= 0.0, axis=(0, -1))
    eta = np.where(eta_resolved(Y), eta, ETA_CAP)
    return eta.min(axis=-1), ok


#: Default bounds of the passive terminations searched by
#: :func:`worst_passive_termination` (SI): operator mass kg, damping N·s/m, stiffness N/m
#: on the master; environment stiffness N/m and damping N·s/m on the tip.
TERMINATION_BOUNDS: dict[str, tuple[float, float]] = {
    "mh": (0.0, 10.0), "bh": (0.0, 50.0), "kh": (0.0, 1e4),
    "ke": (0.0, 1e5), "be": (0.0, 100.0),
}
_TERM_NAMES = ("mh", "bh", "kh", "ke", "be")


def terminated_growth_rate(
    spec: LoopSpec,
    termination: Mapping[str, ArrayLike],
) -> tuple[FloatArray, FloatArray]:
    """Largest real part of the closed-loop poles with passive terminations, batched.

    The operator (mass ``mh``, damping ``bh``, stiffness ``kh`` to ground) holds the master,
    ``fh = −mh p̈ − bh ṗ − kh p``; the environment (``ke``, ``be``) closes the tip,
    ``fe = −ke q2 − be q̇2``. The mass and damping are added to the master's ``m``, ``c``;
    ``kh`` closes ``fh`` on ``p`` in the continuous state space (no delay).

    Parameters
    ----------
    spec : LoopSpec
        A continuous-time loop (its environment, if any, is not used).
    termination : mapping
        ``mh, bh, kh, ke, be`` (kg, N·s/m, N/m, N/m, N·s/m; >= 0), arrays of one
        broadcast shape ``G`` (missing names are 0).

    Returns
    -------
    growth_rate : ndarray, shape G
        ``max Re s``, 1/s (> 0: unstable).
    frequency : ndarray, shape G
        ``|Im s|`` of that pole, rad/s.
    """
    from flexteleop.onedof.linear import continuous_matrices

    params = LoopSpec.check(spec).params
    controller, rate_hz, _, derivative, tau_d_s = spec.unpack()
    if rate_hz is not None:
        raise ParameterError("spec", "passive terminations are searched for a "
                             "continuous-time loop (poles of the digital loop with an "
                             "operator mass are not built here)")
    t = {k: np.asarray(termination.get(k, 0.0), dtype=np.float64) for k in _TERM_NAMES}
    for k, v in t.items():
        if not np.all(np.isfinite(v)) or np.any(v < 0.0):
            raise ParameterError(k, "a passive termination needs finite values >= 0")
    shape = np.broadcast_shapes(*(v.shape for v in t.values()))
    t = {k: np.broadcast_to(v, shape) for k, v in t.items()}
    A, B, _, _ = continuous_matrices(
        LoopSpec.from_options(
            params, controller=controller, derivative=derivative, tau_d_s=tau_d_s
        ),
        ke=t["ke"],
        be=t["be"],
        overrides={"m": params.master.m + t["mh"], "c": params.master.c + t["bh"]},
    )
    A = np.array(np.broadcast_to(A, (*shape, *A.shape[-2:])))
    B = np.broadcast_to(B, (*shape, *B.shape[-2:]))
    A[..., :, 0] -= t["kh"][..., None] * B[..., :, 0]  # fh = −kh p (state 0 is p)
    ev = np.linalg.eigvals(A)
    i_top = np.argmax(ev.real, axis=-1)
    top = np.take_along_axis(ev, i_top[..., None], axis=-1)[..., 0]
    return top.real, np.abs(top.imag)


@dataclass(frozen=True)
class WorstTermination:
    """The most destabilising passive termination found by optimisation.

    Attributes
    ----------
    termination : dict
        ``mh`` kg, ``bh`` N·s/m, ``kh`` N/m, ``ke`` N/m, ``be`` N·s/m (all >= 0).
    growth_rate_1_per_s : float
        Largest real part of the closed-loop poles, 1/s.
    frequency_rad_s : float
        Oscillation frequency of that pole, rad/s.
    damping_to_stabilise_Ns_per_m : float
        Smallest operator damping ``bh`` that makes this termination stable (the other
        parameters kept), N·s/m (``inf`` if none up to 1e6 N·s/m).
    bounds : dict
        Search box, SI.
    starts : int
        Seeded differential-evolution runs, each polished by L-BFGS-B.
    best_per_start_1_per_s : list of float
        Growth rate found by each start (how consistent the optimum is), 1/s.
    controller : str
    at_bound : dict
        Per name, where the optimum sits: ``"lower"`` or ``"upper"`` (the value in
        ``termination`` is then that bound exactly, see :func:`worst_passive_termination`),
        ``"fixed"`` (a box of zero width) or ``"interior"`` (a free argument).
    """

    termination: dict[str, float]
    growth_rate_1_per_s: float
    frequency_rad_s: float
    damping_to_stabilise_Ns_per_m: float
    bounds: dict[str, tuple[float, float]]
    starts: int
    best_per_start_1_per_s: list[float]
    controller: str
    at_bound: dict[str, str] = field(default_factory=dict)

    @property
    def free_arguments(self) -> dict[str, float]:
        """The termination's interior arguments (the ones the optimum fixes), SI."""
        return {k: v for k, v in self.termination.items() if self.at_bound.get(k) == "interior"}


def worst_passive_termination(
    spec: LoopSpec,
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    n_starts: int = 4,
    seed: int = 0,
) -> WorstTermination:
    """Maximise the closed-loop growth rate over passive terminations (bounded box).

    The objective is :func:`terminated_growth_rate`; each of the ``n_starts`` starts is a
    ``scipy.optimize.differential_evolution`` run (seed ``seed + i``, population
    evaluated in one batched eigenvalue call) polished by L-BFGS-B, in the variables
    ``x ∈ [0, 1]`` with ``value = lo + (hi − lo)(10^{3x} − 1)/999`` (zero is reachable,
    small values are resolved). The best start is kept; the spread of the starts is
    reported. A global optimiser gives no certificate: the growth rate found is a lower
    bound of the worst case in the box.

    Each start's optimum is then made canonical, so that what is reported does not
    depend on the optimiser's path (which rounding at the last bit, i.e. another CPU,
    BLAS or scipy, changes): an argument within ``1e-6`` of the box width from a bound is
    set to that bound exactly when the growth rate does not drop by more than
    ``1e-9 max(1, |growth|)`` 1/s, and the remaining (interior) arguments are
    re-maximised by Nelder-Mead (a fixed iteration cap). The growth rate is flat in an
    argument at a bound (its value there carries no information) and quadratic about
    an interior maximum; the eigenvalues are computed to about 1e-9 1/s there, so an
    interior argument is fixed to about 1e-4 relative only (``ke`` of the ``kh = 0``
    optimum: 144.865 ± 0.003 N/m), the growth rate to about 1e-8 relative and the
    damping that removes it to about 1e-6. :attr:`WorstTermination.at_bound` says which
    argument is which.

    Parameters
    ----------
    spec : LoopSpec
        A continuous-time loop.
    bounds : mapping, optional
        ``name -> (lo, hi)`` for ``mh, bh, kh, ke, be`` (default
        :data:`TERMINATION_BOUNDS`), ``0 <= lo <= hi``.
    n_starts : int
        Differential-evolution starts (>= 1).
    seed : int
        Seed of the first start.

    Returns
    -------
    WorstTermination

    Examples
    --------
    >>> w = worst_passive_termination(LoopSpec(controller="proposed"), n_starts=1,
    ...                               bounds={"kh": (0.0, 0.0)})
    >>> w.growth_rate_1_per_s > 0.05, w.termination["kh"]
    (True, 0.0)
    """
    box = dict(TERMINATION_BOUNDS)
    for k, v in (bounds or {}).items():
        if k not in box:
            raise ParameterError("bounds", f"unknown name {k!r}; expected {list(box)}")
        lo_k, hi_k = float(v[0]), float(v[1])
        if not (math.isfinite(lo_k) and math.isfinite(hi_k) and 0.0 <= lo_k <= hi_k):
            raise ParameterError("bounds", f"{k}: need finite 0 <= lo <= hi, got {v}")
        box[k] = (lo_k, hi_k)
    if int(n_starts) < 1:
        raise ParameterError("n_starts", f"must be >= 1, got {n_starts}")
    lo = np.array([box[k][0] for k in _TERM_NAMES])
    span = np.array([box[k][1] - box[k][0] for k in _TERM_NAMES])

    def values(x: FloatArray) -> FloatArray:
        x = np.clip(x, 0.0, 1.0)
        return lo + span * (10.0 ** (3.0 * x) - 1.0) / 999.0

    def growth(x: FloatArray) -> float:
        v = values(np.asarray(x, dtype=np.float64))
        g, _ = terminated_growth_rate(spec, dict(zip(_TERM_NAMES, v, strict=True)))
        return float(g)

    def growth_batch(x: FloatArray) -> FloatArray:
        v = values(np.asarray(x, dtype=np.float64).T)  # (S, 5)
        g, _ = terminated_growth_rate(spec, dict(zip(_TERM_NAMES, v.T, strict=True)))
        return np.asarray(g)

    unit = [(0.0, 1.0)] * len(_TERM_NAMES)
    best_x, best_g, best_where = np.zeros(5), -math.inf, {}
    per_start = []
    for i in range(int(n_starts)):
        # Deterministic by construction: a fixed seed, the whole population evaluated
        # in one call (updating="deferred", no workers), a fixed iteration cap (no
        # time limit), then a deterministic local polish.
        de = scipy.optimize.differential_evolution(
            lambda x: -growth_batch(x), unit, seed=seed + i, tol=1e-10, maxiter=300,
            polish=False, vectorized=True, updating="deferred", workers=1)
        loc = scipy.optimize.minimize(lambda x: -growth(x), de.x, method="L-BFGS-B",
                                      bounds=unit)
        x_i = np.asarray(loc.x if -float(loc.fun) > -float(de.fun) else de.x)
        x_i, g_i, where_i = _canonical_optimum(growth, x_i, lo, span)
        per_start.append(g_i)
        if g_i > best_g:
            best_x, best_g, best_where = x_i, g_i, where_i
    term = dict(zip(_TERM_NAMES, (float(v) for v in values(best_x)), strict=True))
    for k, w in best_where.items():  # the bound exactly, not lo + span (10^{3x} - 1)/999
        if w in ("lower", "fixed"):
            term[k] = box[k][0]
        elif w == "upper":
            term[k] = box[k][1]
    g, f = terminated_growth_rate(spec, term)

    def with_bh(b: float) -> float:
        return float(terminated_growth_rate(spec, {**term, "bh": b})[0])

    b_stab = math.inf
    if float(g) > 0.0:
        hi_b = max(1.0, 2.0 * term["bh"])
        while with_bh(hi_b) > 0.0 and hi_b < 1e6:
            hi_b *= 2.0
        if with_bh(hi_b) <= 0.0:
            # xtol far below the last digit reported; rtol at its floor (4 eps)
            b_stab = float(scipy.optimize.brentq(with_bh, term["bh"], hi_b, xtol=1e-14))
    else:
        b_stab = term["bh"]
    return WorstTermination(term, float(g), float(f), b_stab, box, int(n_starts), per_start,
                            LoopSpec.check(spec).controller_name, dict(best_where))


#: Arguments within this fraction of the box width from a bound are tried at the bound.
_SNAP_SPAN = 1e-6
#: Growth rate a snap to a bound may cost, relative to max(1, |growth|) 1/s.
_SNAP_GROWTH = 1e-9
#: Nelder-Mead tolerance on the interior search variables x in [0, 1] (finer than the
#: rounding noise of the growth rate, ~1e-9 1/s, resolves about the optimum).
_REFINE_XATOL = 1e-9


def _canonical_optimum(
    growth: Callable[[FloatArray], float], x: FloatArray, lo: FloatArray, span: FloatArray
) -> tuple[FloatArray, float, dict[str, str]]:
    """Snap an optimum's arguments to the bounds they sit on and re-maximise the rest.

    ``x`` are the search variables in ``[0, 1]`` (0 is the lower bound, 1 the upper);
    ``lo``, ``span`` the box, SI. Returns the canonical ``x``, its growth rate (1/s) and
    per name ``"lower"``, ``"upper"``, ``"fixed"`` (zero width) or ``"interior"``.
    """
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    val = lo + span * (10.0 ** (3.0 * x) - 1.0) / 999.0
    g = growth(x)
    where: dict[str, str] = {}
    for j, k in enumerate(_TERM_NAMES):
        if span[j] == 0.0:
            where[k] = "fixed"
            x[j] = 0.0
            continue
        where[k] = "interior"
        for side, xb, dist in (("lower", 0.0, val[j] - lo[j]),
                               ("upper", 1.0, lo[j] + span[j] - val[j])):
            if dist > _SNAP_SPAN * span[j]:
                continue
            trial = x.copy()
            trial[j] = xb
            g_t = growth(trial)
            if g_t >= g - _SNAP_GROWTH * max(1.0, abs(g)):
                x, g, where[k] = trial, g_t, side
                break
    free = [j for j, k in enumerate(_TERM_NAMES) if where[k] == "interior"]
    if free:
        def neg(y: FloatArray) -> float:
            z = x.copy()
            z[free] = y
            return -growth(z)

        y0 = x[free]
        step = np.where(y0 > 0.5, -1e-3, 1e-3)
        simplex = np.vstack([y0, y0 + np.diag(step)])
        nm = scipy.optimize.minimize(
            neg, y0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(free),
            options={"xatol": _REFINE_XATOL, "fatol": 1e-14 * max(1.0, abs(g)),
                     "initial_simplex": simplex, "maxiter": 200 * len(free)})
        if -float(nm.fun) >= g:
            x[free] = nm.x
            g = -float(nm.fun)
    return x, float(g), where


def _period(rate_hz: float | None) -> float | None:
    """Controller period, s (None in continuous time)."""
    return None if rate_hz is None else 1.0 / rate_hz
