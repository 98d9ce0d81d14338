"""Steady state of the 1-DOF teleoperator: transmitted stiffness and force ratio.

Three independent routes, which the tests set against each other:

1. **Closed forms** (paper Sec. II-C, signs of docs/conventions.md). At rest every
   velocity and acceleration is zero, ``fh = −fm`` (master), ``fs = fl`` (actuator),
   ``fl = −fe = ke q2`` (tip, spring surface at 0).

   *Proposed* (eqs. 3–5): ``fs = −kc3 (q1 − q2 + fm/kl)`` and ``fs = kl (q1 − q2)`` give
   ``fl = kc3 fh / (kl + kc3)``, i.e. eq. (8) in signed form
   ``fh = (1 + kl/kc3)(−fe)``; with ``p = q2 + fh/kc1`` (eq. 10)
   ``1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))``.

   *Conventional* (ref. [8]), general form with master gain ``ka`` and slave gain
   ``kb``: ``fh = ka (p − q1)``, ``fs = kb (p − q1) = (kb/ka) fh = −fe``, so the force
   ratio is ``ka/kb`` and ``1/kt = 1/ka + (kb/ka)(1/kl + 1/ke)``. With equal gains
   (``ka = kb = kc1``, the controller implemented here) it is the paper's series
   combination ``1/kt = 1/kc1 + 1/kl + 1/ke`` with force ratio 1.

2. **Linear algebra**: the DC solution ``0 = A z + b fh`` of the assembled closed loop,
   for any registered controller (:func:`linear_steady_state`).

3. **Simulation**: a constant operator force held until the slowest closed-loop mode
   has decayed (:func:`measured_stiffness`), continuous or digital.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from flexteleop._validation import check_positive
from flexteleop.core.progress import Progress
from flexteleop.errors import ConvergenceError, ParameterError, SimulationDivergedError
from flexteleop.onedof.controllers.base import get_controller_class, make_controller
from flexteleop.onedof.controllers.position_exchange import (
    ConventionalController,
    ProposedController,
)
from flexteleop.onedof.environment import LinearSpring
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.plant import Q1, Q2, P, Plant1DOF
from flexteleop.onedof.spec import LoopSpec
from flexteleop.operators import Constant

__all__ = [
    "MeasuredStiffness",
    "SteadyState1DOF",
    "analytic_steady_state",
    "conventional_force_ratio",
    "conventional_transmitted_stiffness",
    "linear_steady_state",
    "measured_stiffness",
    "proposed_force_ratio",
    "proposed_transmitted_stiffness",
    "modal_settling_time",
]


def proposed_transmitted_stiffness(kc1: float, kc3: float, kl: float, ke: float) -> float:
    """``kt`` of the proposed controller, N/m: ``1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))``.

    Parameters
    ----------
    kc1, kc3 : float
        Master and slave position gains, N/m.
    kl, ke : float
        Link and environment stiffnesses, N/m.

    Examples
    --------
    >>> round(proposed_transmitted_stiffness(5000.0, 300.0, 200.0, 500.0), 3)
    714.286
    """
    g = _gains(kc1=kc1, kc3=kc3, kl=kl)
    return float(ProposedController.steady_state_stiffness(g, check_positive("ke", ke)))


def proposed_force_ratio(kc3: float, kl: float) -> float:
    """``fh / (−fe) = 1 + kl/kc3`` at steady state, eq. (8) (dimensionless)."""
    return float(ProposedController.steady_state_force_ratio(_gains(kc3=kc3, kl=kl)))


def _gains(**values: float) -> SimpleNamespace:
    # The closed forms live with their controller class (one definition); check here.
    return SimpleNamespace(**{k: check_positive(k, v) for k, v in values.items()})


def conventional_transmitted_stiffness(
    kc1: float, kl: float, ke: float, kc1_slave: float | None = None
) -> float:
    """``kt`` of the conventional controller, N/m.

    ``1/kt = 1/ka + (kb/ka)(1/kl + 1/ke)`` with master gain ``ka = kc1`` and slave
    gain ``kb = kc1_slave`` (default: equal gains, ``1/kt = 1/kc1 + 1/kl + 1/ke``).

    Examples
    --------
    >>> round(conventional_transmitted_stiffness(5000.0, 200.0, 500.0), 3)
    138.889
    """
    if kc1_slave is None:
        g = _gains(kc1=kc1, kl=kl)
        return float(ConventionalController.steady_state_stiffness(g, check_positive("ke", ke)))
    # unequal gains (ka on the master, kb on the slave): no controller class has them
    ka, kb = check_positive("kc1", kc1), check_positive("kc1_slave", kc1_slave)
    kl, ke = check_positive("kl", kl), check_positive("ke", ke)
    return 1.0 / (1.0 / ka + (kb / ka) * (1.0 / kl + 1.0 / ke))


def conventional_force_ratio(kc1: float, kc1_slave: float | None = None) -> float:
    """``fh / (−fe) = ka / kb`` (1 with equal gains)."""
    ka = check_positive("kc1", kc1)
    return 1.0 if kc1_slave is None else ka / check_positive("kc1_slave", kc1_slave)


@dataclass(frozen=True)
class SteadyState1DOF:
    """Steady state per newton of operator force.

    Attributes
    ----------
    controller : str
    kt_N_per_m : float
        Transmitted stiffness ``fh / p``, N/m.
    force_ratio : float
        ``fh / (−fe)`` (dimensionless).
    p_m_per_N, q1_m_per_N, q2_m_per_N : float
        Positions per newton of ``fh``, m/N.
    """

    controller: str
    kt_N_per_m: float
    force_ratio: float
    p_m_per_N: float
    q1_m_per_N: float
    q2_m_per_N: float


def analytic_steady_state(
    params: TeleoperatorParams, ke: float, controller: str
) -> SteadyState1DOF:
    """Closed-form steady state (module docstring) of ``"proposed"`` or ``"conventional"``.

    Raises
    ------
    UnknownNameError
        If the controller is unknown; ParameterError if it has no closed form here.
    """
    get_controller_class(controller)
    g, kl = params.gains, params.slave.kl
    ke = check_positive("ke", ke)
    if controller == "proposed":
        ratio = proposed_force_ratio(g.kc3, kl)
        kt = proposed_transmitted_stiffness(g.kc1, g.kc3, kl, ke)
    elif controller == "conventional":
        ratio = conventional_force_ratio(g.kc1)
        kt = conventional_transmitted_stiffness(g.kc1, kl, ke)
    else:
        raise ParameterError("controller", f"no closed form for {controller!r}; "
                             "use linear_steady_state")
    q2 = 1.0 / (ke * ratio)  # −fe = fh/ratio = ke q2
    q1 = q2 + 1.0 / (kl * ratio)  # fl = −fe
    return SteadyState1DOF(controller, kt, ratio, 1.0 / kt, q1, q2)


def _closed_loop_matrices(
    params: TeleoperatorParams, ke: float, controller: str, rate_hz: float | None,
    delay_samples: int = 0, derivative: str = "exact", tau_d_s: float = 1e-3,
):  # type: ignore[no-untyped-def]
    from flexteleop.onedof.closed_loop import continuous_closed_loop, digital_closed_loop

    plant = Plant1DOF(params)
    ctrl = make_controller(controller, params, rate_hz=rate_hz, delay_samples=delay_samples,
                           derivative=derivative, tau_d_s=tau_d_s)
    if rate_hz is None:
        return continuous_closed_loop(plant, ctrl)
    return digital_closed_loop(plant, ctrl)


def linear_steady_state(
    params: TeleoperatorParams, ke: float, controller: str, *, derivative: str = "exact"
) -> SteadyState1DOF:
    """Steady state of any registered controller from ``0 = A z + b fh`` (fh = 1 N)."""
    cl = _closed_loop_matrices(params, check_positive("ke", ke), controller, None,
                               derivative=derivative)
    a, bh, _ = cl.with_contact(ke, 0.0, 0.0)
    try:
        z = np.linalg.solve(a, -bh)
    except np.linalg.LinAlgError:
        raise ConvergenceError("closed loop has no unique steady state (singular)") from None
    return SteadyState1DOF(controller, 1.0 / z[P], 1.0 / (ke * z[Q2]), z[P], z[Q1], z[Q2])


def modal_settling_time(
    params: TeleoperatorParams, ke: float, controller: str, *, rate_hz: float | None = None,
    delay_samples: int = 0, derivative: str = "exact", tau_d_s: float = 1e-3,
    rtol: float = 1e-7,
) -> float:
    """Time for the slowest closed-loop mode to decay by ``rtol``, s (spring at 0).

    Raises
    ------
    SimulationDivergedError
        If the closed loop is not asymptotically stable (``time_s`` is 0: no run made).
    """
    cl = _closed_loop_matrices(params, ke, controller, rate_hz, delay_samples, derivative,
                               tau_d_s)
    if rate_hz is None:
        a, _, _ = cl.with_contact(ke, 0.0, 0.0)
        sigma = -float(np.max(np.linalg.eigvals(a).real))
    else:
        phi = cl.discretize(LinearSpring(ke).contact_law()).phi[1]
        rho = float(np.max(np.abs(np.linalg.eigvals(phi))))
        sigma = -math.log(rho) * rate_hz if rho > 0 else math.inf
    if not sigma > 0.0:
        raise SimulationDivergedError(
            f"{controller} closed loop is not asymptotically stable (decay rate {sigma:.3g}/s)",
            0.0)
    return math.log(1.0 / rtol) / sigma


@dataclass(frozen=True)
class MeasuredStiffness:
    """Stiffness measured by simulation under a constant operator force.

    Attributes
    ----------
    kt_N_per_m : float
        ``fh / p`` at the end of the run, N/m.
    force_ratio : float
        ``fh / (−fe)`` at the end of the run.
    fh_N, p_m, q2_m, fe_N : float
        Final values, N and m.
    duration_s : float
        Simulated time, s.
    """

    kt_N_per_m: float
    force_ratio: float
    fh_N: float
    p_m: float
    q2_m: float
    fe_N: float
    duration_s: float


def measured_stiffness(
    spec: LoopSpec,
    *,
    force_N: float = 1.0,
    rtol: float = 1e-7,
    max_duration_s: float = 1e5,
    progress: Progress | None = None,
) -> MeasuredStiffness:
    """Hold ``fh = force_N`` from t = 0 until steady state; ``kt = fh/p``, ratio ``fh/(−fe)``.

    The run lasts :func:`modal_settling_time` (slowest mode decayed by ``rtol``, computed for
    the environment's stiffness) plus 10 %.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller and timing (continuous, or digital with its delay).
        Its environment defaults to the paper's ``LinearSpring(500 N/m)``.
    force_N : float
        Operator force, N (non-zero).
    progress : callable(fraction), optional
        Passed to :func:`simulate_1dof`.

    Raises
    ------
    SimulationDivergedError
        Unstable closed loop. ConvergenceError: no steady state within
        ``max_duration_s`` or not settled at the end.

    Examples
    --------
    >>> m = measured_stiffness(LoopSpec(controller="proposed"))
    >>> round(m.kt_N_per_m, 2), round(m.force_ratio, 4)
    (714.29, 1.6667)
    """
    from flexteleop.onedof.simulate import simulate_1dof

    LoopSpec.check(spec)
    if spec.environment is None:
        spec = spec.replace(environment=LinearSpring(500.0))
    params, rate_hz = spec.params, spec.rate_hz
    law = spec.environment.contact_law()  # type: ignore[union-attr]
    if not force_N or not math.isfinite(force_N):
        raise ParameterError("force_N", f"must be finite and non-zero, got {force_N}")
    try:
        t_set = modal_settling_time(params, max(law.ke, 1e-9), spec.unpack()[0], rate_hz=rate_hz,
                              delay_samples=spec.delay_samples, derivative=spec.derivative,
                              tau_d_s=spec.tau_d_s, rtol=rtol)
    except SimulationDivergedError:
        # Unstable: let a short run show when it blows up (raises with the time).
        simulate_1dof(spec, Constant(force_N), duration_s=10.0, progress=progress)
        raise ConvergenceError(f"{spec.controller_name}: closed loop not asymptotically "
                               "stable, no steady state") from None
    duration = 1.1 * t_set + 0.1
    if duration > max_duration_s:
        raise ConvergenceError(f"steady state needs {duration:.3g} s > max_duration_s")
    if rate_hz is None:
        dt = duration / 2000.0
    else:
        ticks = int(duration * rate_hz) + 1
        stride = max(1, ticks // 2000)
        dt = stride / rate_hz
        duration = (ticks // stride + 1) * dt
    res = simulate_1dof(spec, Constant(force_N), duration_s=duration, output_dt_s=dt,
                        progress=progress)
    p, fe, q2 = float(res.p_m[-1]), float(res.fe_N[-1]), float(res.q2_m[-1])
    tail = res.p_m[-len(res.p_m) // 20:]
    if np.max(np.abs(tail - p)) > 1e3 * rtol * abs(p) or p == 0.0 or fe == 0.0:
        raise ConvergenceError("no steady state reached (position still moving or zero)")
    return MeasuredStiffness(force_N / p, force_N / -fe, force_N, p, q2, fe, float(res.t_s[-1]))
