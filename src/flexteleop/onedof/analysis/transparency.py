"""Transmitted impedance, transparency ratio and transparency bandwidth (1-DOF).

Stiffness form throughout: the environment is ``Ze(jω) = −fe/q2 = ke + jω be`` (N/m;
a spring has ``Ze = ke``), and the impedance the operator feels is
``Zt(jω) = fh/p`` (N/m), the closed loop's master compliance inverted. The velocity
forms are ``Ze/(jω)`` and ``Zt/(jω)``; the *ratio* ``Zt/Ze`` is the same in both.

At ``ω → 0``, ``Zt`` is the steady-state transmitted stiffness ``kt``
(docs/conventions.md): proposed ``1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))``, conventional
``1/kt = 1/kc1 + 1/kl + 1/ke``, feed-forward variant ``1/kt = 1/kc1 + 1/ke``. The
*transparency bandwidth* is the highest frequency up to which ``|Zt/Ze|`` stays within
``±tolerance_db`` of its value at ``ω = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from flexteleop._validation import check_nonnegative, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import ParameterError
from flexteleop.onedof.analysis.passivity import (
    check_below_nyquist,
    default_omega_range,
    frequency_grid,
)
from flexteleop.onedof.linear import (
    _omega,
    closed_loop_eigenvalues,
    dynamic_stiffness,
    inv3_entries,
    is_stable,
)
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec

__all__ = [
    "TransparencyResult",
    "closed_loop_stable",
    "transmitted_impedance",
    "transmitted_stiffness_dc",
    "transparency",
]


def transmitted_impedance(
    spec: LoopSpec,
    omega: ArrayLike,
    *,
    ke: ArrayLike,
    be: ArrayLike = 0.0,
    overrides: Mapping[str, ArrayLike] | None = None,
) -> NDArray[np.complex128]:
    """``Zt(jω) = fh/p`` with the tip port closed by ``Ze = ke + jω be``.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
    omega : array_like, shape (n,)
        Frequencies, rad/s (>= 0; ``ω = 0`` gives ``kt``).
    ke : array_like
        Environment stiffness, N/m (> 0).
    be : array_like
        Environment damping, N·s/m (>= 0).
    overrides : mapping, optional
        Parameter arrays (batched evaluation).

    Returns
    -------
    ndarray, shape (*G, n), complex, N/m
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    if np.any(np.asarray(ke, dtype=np.float64) <= 0.0):
        raise ParameterError("ke", "must be > 0 for a transmitted stiffness")
    dyn = dynamic_stiffness(spec, omega, ke=ke, be=be, overrides=overrides)
    return 1.0 / inv3_entries(dyn)[..., 0, 0]


def transmitted_stiffness_dc(
    params: TeleoperatorParams, ke: ArrayLike, *, controller: str = "proposed",
    overrides: Mapping[str, ArrayLike] | None = None,
) -> FloatArray:
    """Steady-state ``kt = fh/p``, N/m, from the linear model at ``ω = 0``.

    Digital and continuous controllers share it (``z = 1`` is ``s = 0``), and so do both
    forms of ``ḟm``.

    Examples
    --------
    >>> from flexteleop.onedof import TeleoperatorParams
    >>> round(float(transmitted_stiffness_dc(TeleoperatorParams.paper(), 500.0)), 6)
    714.285714
    """
    return transmitted_impedance(
        LoopSpec.from_options(params, controller=controller), [0.0], ke=ke, overrides=overrides
    )[..., 0].real


def closed_loop_stable(
    spec: LoopSpec,
    *,
    ke: float,
    be: float = 0.0,
) -> bool | None:
    """Poles of the loop closed by the environment; ``None`` for continuous + delay."""
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    if rate_hz is None and delay_s > 0.0:
        return None
    ev, discrete = closed_loop_eigenvalues(spec, ke=ke, be=be)
    return bool(is_stable(ev, discrete, period_s=_period(rate_hz)))


@short_repr
@dataclass(frozen=True)
class TransparencyResult:
    """Transparency of the teleoperator against one linear environment.

    Attributes
    ----------
    omega_rad_s : ndarray, shape (n,)
        Frequencies, rad/s.
    zt_N_per_m : ndarray, shape (n,), complex
        Transmitted impedance ``fh/p``, N/m.
    ze_N_per_m : ndarray, shape (n,), complex
        Environment impedance ``ke + jω be``, N/m.
    kt_dc_N_per_m : float
        ``Zt(0)``: the steady-state transmitted stiffness, N/m.
    ratio_dc : float
        ``kt/ke`` (dimensionless).
    bandwidth_rad_s : float
        Transparency bandwidth, rad/s (``omega_max`` if never left the band).
    bandwidth_within_grid : bool
        False if ``|Zt/Ze|`` stayed in the band up to ``omega_max``.
    tolerance_db : float
    stable : bool or None
        Closed-loop stability with this environment (``None``: not computed, continuous
        time with a delay).
    ke_N_per_m, be_Ns_per_m : float
    controller : str
    rate_hz : float or None
    delay_s : float
    """

    omega_rad_s: FloatArray
    zt_N_per_m: NDArray[np.complex128]
    ze_N_per_m: NDArray[Any]
    kt_dc_N_per_m: float
    ratio_dc: float
    bandwidth_rad_s: float
    bandwidth_within_grid: bool
    tolerance_db: float
    stable: bool | None
    ke_N_per_m: float
    be_Ns_per_m: float
    controller: str
    rate_hz: float | None
    delay_s: float

    @property
    def ratio(self) -> NDArray[np.complex128]:
        """``Zt/Ze`` (dimensionless), shape (n,)."""
        return self.zt_N_per_m / self.ze_N_per_m

    @property
    def ratio_db(self) -> FloatArray:
        """``20 log10 |Zt/Ze|``, dB."""
        return 20.0 * np.log10(np.abs(self.ratio))

    @property
    def phase_deg(self) -> FloatArray:
        """``∠(Zt/Ze)``, degrees (unwrapped)."""
        return np.degrees(np.unwrap(np.angle(self.ratio)))


def transparency(
    spec: LoopSpec,
    *,
    ke: float = 500.0,
    be: float = 0.0,
    omega: ArrayLike | None = None,
    n_omega: int = 400,
    tolerance_db: float = 3.0,
) -> TransparencyResult:
    """Transmitted impedance and transparency bandwidth against ``Ze = ke + jω be``.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
    ke : float
        Environment stiffness, N/m (> 0). Paper value 500 N/m.
    be : float
        Environment damping, N·s/m (>= 0).
    omega : array_like, shape (n,), optional
        Increasing frequencies > 0, rad/s (default: log grid over
        :func:`~flexteleop.onedof.analysis.passivity.default_omega_range`).
    n_omega : int
        Points of the default grid.
    tolerance_db : float
        Band half-width for the bandwidth, dB (> 0).

    Returns
    -------
    TransparencyResult

    Examples
    --------
    >>> from flexteleop.onedof import LoopSpec
    >>> r = transparency(LoopSpec(controller="conventional"))
    >>> round(r.kt_dc_N_per_m, 4), r.stable
    (138.8889, True)
    """
    LoopSpec.check(spec)
    controller, rate_hz, delay_s, derivative, tau_d_s = spec.unpack()
    ke = check_positive("ke", ke)
    be = check_nonnegative("be", be)
    tol = check_positive("tolerance_db", tolerance_db)
    if omega is None:
        lo, hi = default_omega_range(rate_hz)
        w = frequency_grid(lo, hi, n_omega)
    else:
        w = _omega(omega)
        if w.size < 2 or np.any(w <= 0.0) or np.any(np.diff(w) <= 0.0):
            raise ParameterError("omega", "must be >= 2 increasing frequencies > 0 rad/s")
    check_below_nyquist("omega", float(w[-1]), rate_hz)
    zt = transmitted_impedance(spec, w, ke=ke, be=be)
    kt0 = float(transmitted_impedance(spec, [0.0], ke=ke, be=be)[0].real)
    ze = ke + 1j * w * be
    ratio0 = kt0 / ke

    def dev(x: float) -> float:
        z = transmitted_impedance(spec, [x], ke=ke, be=be)[0]
        return abs(20.0 * math.log10(abs(z / (ke + 1j * x * be)) / ratio0)) - tol

    d = np.abs(20.0 * np.log10(np.abs(zt / ze) / ratio0)) - tol
    out = np.nonzero(d > 0.0)[0]
    if out.size == 0:
        bw, within = float(w[-1]), False
    elif out[0] == 0:
        bw, within = float(w[0]), True
    else:
        i = int(out[0])
        bw = float(scipy.optimize.brentq(dev, w[i - 1], w[i], xtol=1e-10 * w[i]))
        within = True
    return TransparencyResult(
        omega_rad_s=w, zt_N_per_m=zt, ze_N_per_m=ze, kt_dc_N_per_m=kt0, ratio_dc=ratio0,
        bandwidth_rad_s=bw, bandwidth_within_grid=within, tolerance_db=tol,
        stable=closed_loop_stable(spec, ke=ke, be=be),
        ke_N_per_m=ke, be_Ns_per_m=be, controller=controller, rate_hz=rate_hz,
        delay_s=float(delay_s),
    )


def _period(rate_hz: float | None) -> float | None:
    """Controller period, s (None in continuous time)."""
    return None if rate_hz is None else 1.0 / rate_hz
