"""Closed-loop poles, stability maps and digital stability limits (1-DOF).

All pole computations are batched: the closed-loop matrices of a whole grid of
parameter sets are stacked and their eigenvalues computed by one ``numpy.linalg.eigvals``
call; absolute stability over a grid uses batched frequency responses (row by row, to
bound memory). With a linear environment the poles decide stability exactly, for the
continuous and for the digital (ZOH + discrete controller) closed loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexteleop._validation import (
    as_finite_array,
    check_allocation,
    check_nonnegative,
    check_positive,
)
from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import BoolArray, FloatArray
from flexteleop.errors import ParameterError
from flexteleop.onedof.analysis.passivity import default_omega_range, frequency_grid, min_eta_batch
from flexteleop.onedof.linear import (
    _PLANT_NAMES,
    closed_loop_eigenvalues,
    get_linear_controller,
    is_stable,
    refuse_continuous_delay,
    stability_margin,
)
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec

__all__ = [
    "PoleResult",
    "StabilityMap",
    "StiffnessLimit",
    "closed_loop_poles",
    "max_stable_stiffness",
    "rate_stability_threshold",
    "stability_map",
    "stable_batch",
    "stiffness_limit_vs_rate",
]



@short_repr
@dataclass(frozen=True)
class PoleResult:
    """Closed-loop poles with a linear environment.

    Attributes
    ----------
    poles : ndarray, shape (n,), complex
        ``s`` in rad/s (continuous) or ``z`` (digital).
    discrete : bool
    stable : bool
    margin : float
        ``max Re s`` (1/s) or ``max |z|``.
    """

    poles: NDArray[np.complex128]
    discrete: bool
    stable: bool
    margin: float


def stable_batch(
    spec: LoopSpec,
    *,
    ke: ArrayLike = 500.0,
    be: ArrayLike = 0.0,
    overrides: Mapping[str, ArrayLike] | None = None,
) -> tuple[BoolArray, FloatArray]:
    """Stability of many closed loops at once (batched eigenvalues).

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
        In continuous time its ``delay_s`` must be 0 (poles of a delayed continuous loop
        are not computed); see :func:`~flexteleop.onedof.linear.controller_matrix`.
    ke, be : array_like
        Environment stiffness (N/m) and damping (N·s/m), broadcast with ``overrides``.
    overrides : mapping, optional
        Parameter arrays.

    Returns
    -------
    stable : ndarray of bool, shape G
    margin : ndarray, shape G
        Spectral abscissa (1/s) or spectral radius.
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    refuse_continuous_delay(rate_hz, delay_s)
    ev, discrete = closed_loop_eigenvalues(spec, ke=ke, be=be, overrides=overrides)
    stable = is_stable(ev, discrete, period_s=_period(rate_hz))
    return stable, stability_margin(ev, discrete)


def closed_loop_poles(
    spec: LoopSpec,
    *,
    ke: float = 500.0,
    be: float = 0.0,
) -> PoleResult:
    """Poles of the teleoperator closed by ``fe = −ke q2 − be q̇2`` (operator force-free).

    Examples
    --------
    >>> from flexteleop.onedof import LoopSpec
    >>> r = closed_loop_poles(LoopSpec.from_options(rate_hz=1000.0))
    >>> r.discrete, r.stable
    (True, False)
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    ke = check_nonnegative("ke", ke)
    refuse_continuous_delay(rate_hz, delay_s)
    ev, discrete = closed_loop_eigenvalues(spec, ke=ke, be=be)
    stable = bool(is_stable(ev, discrete, period_s=_period(rate_hz)))
    return PoleResult(ev, discrete, stable,
                      float(stability_margin(ev, discrete)))


@short_repr
@dataclass(frozen=True)
class StabilityMap:
    """Stability over a grid of two parameters.

    Attributes
    ----------
    x_name, y_name : str
        Paper names of the swept parameters (``ke`` for the environment).
    x_values, y_values : ndarray, shapes (nx,), (ny,)
        Grid values, SI units.
    stable : ndarray of bool, shape (ny, nx)
        Closed loop with the environment stable.
    margin : ndarray, shape (ny, nx)
        Spectral abscissa ``max Re s`` (1/s) or spectral radius ``max |z|``.
    absolutely_stable : ndarray of bool, shape (ny, nx), or None
        Llewellyn's criterion on the map's frequency grid (``None`` if not computed).
    min_eta : ndarray, shape (ny, nx), or None
        Smallest resolved ``η`` on that grid.
    omega_rad_s : ndarray, shape (n,), or None
        Frequency grid used for the absolute-stability map, rad/s.
    controller : str
    rate_hz : float or None
    delay_s : float
    ke_N_per_m : float
        Environment stiffness when it is not a map axis, N/m.
    """

    x_name: str
    x_values: FloatArray
    y_name: str
    y_values: FloatArray
    stable: BoolArray
    margin: FloatArray
    absolutely_stable: BoolArray | None
    min_eta: FloatArray | None
    omega_rad_s: FloatArray | None
    controller: str
    rate_hz: float | None
    delay_s: float
    ke_N_per_m: float

    @property
    def stable_fraction(self) -> float:
        """Fraction of grid points with a stable closed loop."""
        return float(self.stable.mean())


def _axis(name: str, values: ArrayLike) -> FloatArray:
    if name not in (*_PLANT_NAMES, "ke", "be"):
        from flexteleop.errors import UnknownNameError

        raise UnknownNameError("parameter", name, [*_PLANT_NAMES, "ke", "be"])
    v = as_finite_array(name, values, (None,))
    if v.size < 2:
        raise ParameterError(name, "a map axis needs at least 2 values")
    return v


def stability_map(
    spec: LoopSpec,
    x: tuple[str, ArrayLike],
    y: tuple[str, ArrayLike],
    *,
    ke: float = 500.0,
    be: float = 0.0,
    absolute: bool = True,
    omega: ArrayLike | None = None,
    n_omega: int = 200,
    progress: Progress | None = None,
) -> StabilityMap:
    """Stable / unstable (and absolutely stable or not) over a 2-D parameter grid.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
    x, y : (str, array_like)
        Parameter name (paper symbol, or ``ke``) and its values (SI), e.g.
        ``("kc3", np.logspace(1, 4, 200))``.
    ke, be : float
        Environment (N/m, N·s/m) unless swept.
    absolute : bool
        Also evaluate Llewellyn's criterion (independent of ``ke``).
    omega : array_like, optional
        Frequency grid for the criterion, rad/s (default: ``n_omega`` log points over
        :func:`~flexteleop.onedof.analysis.passivity.default_omega_range`).
    progress : callable, optional
        ``progress(fraction)`` after each row of the map
        (:class:`~flexteleop.core.progress.Progress`).

    Returns
    -------
    StabilityMap

    Examples
    --------
    >>> import numpy as np
    >>> from flexteleop.onedof import LoopSpec
    >>> m = stability_map(LoopSpec(), ("kc3", [100.0, 1000.0]),
    ...                   ("kc4", [100.0, 300.0]), n_omega=50)
    >>> m.stable.shape
    (2, 2)
    """
    controller, rate_hz, delay_s, _, _ = LoopSpec.check(spec).unpack()
    get_linear_controller(controller)
    xn, xv = x[0], _axis(x[0], x[1])
    yn, yv = y[0], _axis(y[0], y[1])
    if xn == yn:
        raise ParameterError(yn, "the two map axes must be different parameters")
    ke = check_positive("ke", ke)
    nx, ny = xv.size, yv.size
    check_allocation(f"{xn} x {yn} grid", nx * ny, 4, hint="use fewer grid points")
    stable = np.zeros((ny, nx), dtype=bool)
    margin = np.zeros((ny, nx))
    abs_ok = np.zeros((ny, nx), dtype=bool) if absolute else None
    min_eta = np.zeros((ny, nx)) if absolute else None
    if absolute:
        lo, hi = default_omega_range(rate_hz)
        w = frequency_grid(lo, hi, n_omega) if omega is None else as_finite_array(
            "omega", omega, (None,))
    else:
        w = None
    for j in range(ny):
        ov: dict[str, ArrayLike] = {xn: xv, yn: np.full(nx, yv[j])}
        env = {"ke": ov.pop("ke", ke), "be": ov.pop("be", be)}
        st, mg = stable_batch(spec, overrides=ov, **env)  # type: ignore[arg-type]
        stable[j], margin[j] = st, mg
        if absolute and w is not None and abs_ok is not None and min_eta is not None:
            me, ok = min_eta_batch(spec, w, ov)
            ops = _open_port_batch(spec, ov)
            min_eta[j], abs_ok[j] = np.broadcast_to(me, (nx,)), np.broadcast_to(ok & ops, (nx,))
        if progress is not None:
            progress((j + 1) / ny)
    return StabilityMap(xn, xv, yn, yv, stable, margin, abs_ok, min_eta, w, controller,
                        rate_hz, float(delay_s), ke)


def _open_port_batch(spec: LoopSpec, ov: Mapping[str, ArrayLike]) -> BoolArray:
    """Is the loop with the tip port open stable at each point of the overrides ``ov``?"""
    ev, discrete = closed_loop_eigenvalues(spec, overrides=ov, deflate_translation=True)
    return is_stable(ev, discrete, period_s=_period(spec.rate_hz))


def max_stable_stiffness(
    spec: LoopSpec,
    *,
    be: float = 0.0,
    ke_range: tuple[float, float] = (1.0, 1e8),
    n_scan: int = 81,
    rtol: float = 1e-6,
) -> float:
    """Largest ``ke`` such that the loop is stable for every ``ke' ∈ [ke_lo, ke]``.

    A log scan of ``ke_range`` finds the first unstable stiffness; bisection (in log)
    refines the boundary to ``rtol``.

    Returns
    -------
    float
        N/m. ``0.0`` if already unstable at ``ke_lo``; ``inf`` if stable over the whole
        range.
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    lo, hi = (check_positive("ke_range", v) for v in ke_range)
    if not lo < hi:
        raise ParameterError("ke_range", f"must be increasing, got {ke_range}")
    kes = np.logspace(math.log10(lo), math.log10(hi), n_scan)
    st, _ = stable_batch(spec, ke=kes, be=be)
    if not st[0]:
        return 0.0
    bad = np.nonzero(~st)[0]
    if bad.size == 0:
        return math.inf
    a, b = math.log(kes[bad[0] - 1]), math.log(kes[bad[0]])
    while b - a > rtol:
        mid = 0.5 * (a + b)
        ok, _ = stable_batch(spec, ke=math.exp(mid), be=be)
        if bool(ok):
            a = mid
        else:
            b = mid
    return math.exp(a)


@short_repr
@dataclass(frozen=True)
class StiffnessLimit:
    """Largest stable environment stiffness against controller rate.

    Attributes
    ----------
    rate_hz : ndarray, shape (n,)
    ke_max_N_per_m : dict of str to ndarray, shape (n,)
        Per controller; 0 = unstable already at the softest stiffness, inf = stable up
        to the scan's upper end.
    delay_s : float
    ke_range : (float, float)
        Scanned stiffness range, N/m.
    continuous_ke_max_N_per_m : dict of str to float
        The same limit with the continuous controller (no delay).
    effective_delay_s : ndarray, shape (n,), optional
        The delay used at each rate, s: ``delay_s`` itself, or with
        ``delay_rounding="up"`` the next whole number of periods.
    """

    rate_hz: FloatArray
    ke_max_N_per_m: dict[str, FloatArray]
    delay_s: float
    ke_range: tuple[float, float]
    continuous_ke_max_N_per_m: dict[str, float]
    effective_delay_s: FloatArray | None = None


#: Largest delay, in controller periods, that :func:`rate_stability_threshold` scans.
MAX_DELAY_PERIODS = 50


def delay_in_periods(delay_s: float, rate_hz: float, rounding: str = "exact") -> float:
    """The delay a digital controller at ``rate_hz`` realises, s (whole periods).

    ``rounding="exact"`` requires ``delay_s`` to be a whole number of periods (else
    :class:`ParameterError`, as :func:`~flexteleop.onedof.linear.delay_samples`);
    ``"up"`` uses ``ceil(delay_s·rate_hz)`` periods: a sample that arrives between two
    ticks is used at the next one (a delay of 2.5 periods acts as 3).
    """
    from flexteleop.onedof.spec import delay_samples

    d = check_nonnegative("delay_s", delay_s)
    r = check_positive("rate_hz", rate_hz)
    if rounding == "exact":
        return delay_samples(d, r) / r
    if rounding != "up":
        raise ParameterError("delay_rounding", f"must be 'exact' or 'up', got {rounding!r}")
    n = d * r
    k = round(n)
    n_up = k if abs(n - k) <= 1e-9 * max(1.0, n) else math.ceil(n)
    return n_up / r


def stiffness_limit_vs_rate(
    params: TeleoperatorParams,
    rates_hz: ArrayLike,
    *,
    controllers: tuple[str, ...] = ("proposed", "conventional", "feedforward"),
    delay_s: float = 0.0,
    ke_range: tuple[float, float] = (1.0, 1e8),
    progress: Progress | None = None,
    delay_rounding: str = "exact",
) -> StiffnessLimit:
    """:func:`max_stable_stiffness` for each rate and controller (digital, exact poles).

    Parameters
    ----------
    rates_hz : array_like, shape (n,)
        Controller rates, Hz (> 0; with ``delay_rounding="exact"`` each must make
        ``delay_s`` a whole number of periods).
    delay_rounding : {"exact", "up"}
        See :func:`delay_in_periods`; the delay used is ``effective_delay_s``.
    """
    rates = as_finite_array("rates_hz", rates_hz, (None,))
    if rates.size == 0 or np.any(rates <= 0.0):
        raise ParameterError("rates_hz", "needs at least one rate, all > 0 Hz")
    eff = np.array([delay_in_periods(delay_s, float(r), delay_rounding) for r in rates])
    out: dict[str, FloatArray] = {}
    total = len(controllers) * rates.size
    done = 0
    for c in controllers:
        vals = np.empty(rates.size)
        for i, r in enumerate(rates):
            vals[i] = max_stable_stiffness(
                LoopSpec.from_options(params, controller=c, rate_hz=float(r),
                                      delay_s=float(eff[i])),
                ke_range=ke_range,
            )
            done += 1
            if progress is not None:
                progress(done / total)
        out[c] = vals
    cont = {c: max_stable_stiffness(LoopSpec.from_options(params, controller=c), ke_range=ke_range)
            for c in controllers}
    return StiffnessLimit(rates, out, float(delay_s), ke_range, cont, eff)


def rate_stability_threshold(
    params: TeleoperatorParams,
    *,
    ke: float = 500.0,
    be: float = 0.0,
    controller: str = "proposed",
    rate_range: tuple[float, float] = (50.0, 1e6),
    n_scan: int = 61,
    rtol: float = 1e-6,
    delay_s: float = 0.0,
) -> float:
    """Lowest controller rate from which the digital loop stays stable, Hz.

    With ``delay_s > 0`` only the rates at which the delay is a whole number of periods,
    ``N/delay_s`` (``N = 1 … MAX_DELAY_PERIODS``, within ``rate_range``), are tested: the
    answer is the smallest such rate from which every larger one of them is stable. In
    between, a delay rounded up to whole periods (:func:`delay_in_periods`, ``"up"``)
    is longer by up to one period, and stability has a saw-tooth pattern in the rate
    (stable just below ``N/delay_s``, unstable just above). ``inf``: unstable at the
    largest tested rate. The closed loop has ``≈ 6 (N + 1)`` states.

    A float from the batched closed-loop poles of :func:`stable_batch` (any controller
    the linear analysis knows). Not to be confused with
    :func:`flexteleop.onedof.analysis.digital_rate.slowest_stable_rate` (also exported as
    ``flexteleop.slowest_stable_rate``), the simulation engineer's independent scan
    that returns a :class:`~flexteleop.onedof.analysis.digital_rate.DigitalRateResult`; the
    tests check that both find the same rate.

    Scans ``rate_range`` downwards from its top (which must be stable) and bisects the
    first unstable rate. ``inf`` if unstable even at the top; the bottom of the range if
    stable throughout.
    """
    lo, hi = (check_positive("rate_range", v) for v in rate_range)
    rates = np.logspace(math.log10(hi), math.log10(lo), n_scan)

    d = check_nonnegative("delay_s", delay_s)
    if d > 0.0:
        ns = [n for n in range(1, MAX_DELAY_PERIODS + 1) if lo <= n / d <= hi]
        if not ns:
            raise ParameterError("delay_s", f"no rate N/delay_s (N = 1..{MAX_DELAY_PERIODS})"
                                 f" lies in rate_range {rate_range} Hz")
        found = math.inf
        for n in reversed(ns):
            st, _ = stable_batch(
                LoopSpec.from_options(params, controller=controller, rate_hz=n / d, delay_s=d),
                ke=ke,
                be=be,
            )
            if not bool(st):
                break
            found = n / d
        return found

    def ok(r: float) -> bool:
        st, _ = stable_batch(
            LoopSpec.from_options(params, controller=controller, rate_hz=r), ke=ke, be=be
        )
        return bool(st)

    if not ok(float(rates[0])):
        return math.inf
    prev = float(rates[0])
    for r in rates[1:]:
        if not ok(float(r)):
            a, b = math.log(float(r)), math.log(prev)
            while b - a > rtol:
                mid = 0.5 * (a + b)
                if ok(math.exp(mid)):
                    b = mid
                else:
                    a = mid
            return math.exp(b)
        prev = float(r)
    return lo


def _period(rate_hz: float | None) -> float | None:
    """Controller period, s (None in continuous time)."""
    return None if rate_hz is None else 1.0 / rate_hz
