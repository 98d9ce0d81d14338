"""Deterministic time simulation of the 1-DOF teleoperator: :func:`simulate_1dof`.

How it integrates (no hand-written Runge–Kutta):

* Between grid points the closed loop is linear in each contact regime, so it is
  advanced by its **exact discretisation** (matrix exponentials,
  :func:`flexteleop.onedof._expm.expm_small`): ZOH on the digital controller's
  forces, first-order hold on ``fh`` (see :mod:`flexteleop.onedof.closed_loop` for
  why). The grid is the controller's ticks (digital) or ``output_dt_s`` (continuous,
  default 1 ms). The recursion runs in a cached numba kernel; the per-loop setup
  (closed loop, exponentials, spectral radius) is cached per ``(spec, contact law,
  step)``. ``flexteleop bench teleop-1dof`` times it (target: 2 ms for 10 s at 1 kHz).
* A unilateral environment switches regime when the tip crosses the surface. The
  kernel stops at any grid interval whose end lies in another regime, and that one
  interval is integrated by ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) with a
  terminal event on ``q2 = surface``, restarted in the new regime at the event. A
  contact shorter than one grid interval that starts and ends inside it is not seen.
* Divergence: a non-finite state, or a plant position/velocity beyond
  :data:`DIVERGENCE_BOUND` (SI), raises :class:`SimulationDivergedError` with the time.
  NaN is never returned.
"""

from __future__ import annotations

import math
import os
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from flexteleop._validation import check_allocation, check_positive
from flexteleop.core.progress import Progress
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import (
    ConvergenceError,
    ParameterError,
    SimulationDivergedError,
)
from flexteleop.files import write_csv, write_npz
from flexteleop.onedof.closed_loop import (
    MAX_SIMULATION_RATE_HZ,
    ContinuousClosedLoop,
    DigitalClosedLoop,
    PiecewiseAffineMap,
    continuous_closed_loop,
    digital_closed_loop,
)
from flexteleop.onedof.environment import ContactLaw, Environment1DOF
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.plant import DP, DQ1, DQ2, POSITIONS, Q1, Q2, P, Plant1DOF
from flexteleop.onedof.sensor import measure
from flexteleop.onedof.spec import LoopSpec
from flexteleop.operators import OperatorForce

__all__ = ["DIVERGENCE_BOUND", "SimulationPlan", "SimulationResult", "check_simulation_1dof",
           "simulate_1dof"]

#: A plant position (m) or velocity (m/s) beyond this magnitude means divergence.
DIVERGENCE_BOUND: float = 1e3

_COLUMNS: tuple[str, ...] = (
    "t_s", "p_m", "v_m_s", "q1_m", "v1_m_s", "q2_m", "v2_m_s",
    "fh_N", "fe_N", "fm_N", "fs_N",
)


@short_repr
@dataclass
class SimulationResult:
    """Time series of one run (time first, all arrays shape (n_samples,), SI).

    Attributes
    ----------
    t_s : time, s.
    p_m, v_m_s : master position (m) and velocity ṗ (m/s).
    q1_m, v1_m_s : slave actuator position (m) and velocity (m/s).
    q2_m, v2_m_s : slave tip position (m) and velocity (m/s).
    fh_N : operator force on the master, N.
    fe_N : force the environment applies to the tip, N (negative while pressing in).
    fm_N, fs_N : master and slave actuator forces, N (digital: the value held from t_k).
    status : int
        0 = success (divergence raises instead).
    message : str
        Human-readable outcome.
    controller, rate_hz, delay_s, derivative : run settings (rate_hz None = continuous).
    spectral_radius : float
        Largest ``|eig|`` of the closed-loop map over one grid step, over the contact
        regimes (> 1 means unstable for a linear environment).
    n_steps, n_switch_intervals, n_events, nfev, wall_time_s : counters.
    """

    t_s: FloatArray
    p_m: FloatArray
    v_m_s: FloatArray
    q1_m: FloatArray
    v1_m_s: FloatArray
    q2_m: FloatArray
    v2_m_s: FloatArray
    fh_N: FloatArray
    fe_N: FloatArray
    fm_N: FloatArray
    fs_N: FloatArray
    status: int = 0
    message: str = "success"
    controller: str = "proposed"
    rate_hz: float | None = None
    delay_s: float = 0.0
    derivative: str = "exact"
    spectral_radius: float = math.nan
    n_steps: int = 0
    n_switch_intervals: int = 0
    n_events: int = 0
    nfev: int = 0
    wall_time_s: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when ``status == 0``."""
        return self.status == 0

    def to_columns(self) -> dict[str, FloatArray]:
        """The time series as unit-suffixed columns (``t_s, p_m, v_m_s, ...``)."""
        return {name: getattr(self, name) for name in _COLUMNS}

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` to a CSV file atomically."""
        return write_csv(path, self.to_columns())

    def save_npz(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`to_columns` to a compressed NPZ file atomically."""
        return write_npz(path, self.to_columns())

    # What a campaign's metrics read of a run (flexteleop.campaigns._metrics.CampaignResult).
    def speed_m_s(self) -> FloatArray:
        """``|(ṗ, q̇2)|`` per sample, shape (n,), m/s: the speed whose envelope shows a
        growing mode of master or tip."""
        return np.asarray(np.hypot(self.v_m_s, self.v2_m_s))

    def tracking_error_m(self) -> FloatArray:
        """``|p − q2|`` per sample, shape (n,), m."""
        return np.asarray(np.abs(self.p_m - self.q2_m))

    def tip_force_norm_N(self) -> FloatArray:
        """``|fe|`` per sample, shape (n,), N."""
        return np.asarray(np.abs(self.fe_N))

    def health_flagged(self) -> bool:
        """False: a 1-DOF run has no run-health monitor (a divergence raises instead)."""
        return False

    def steady_slopes(self) -> Any:
        """Least-squares slopes over the second half of the run
        (:func:`~flexteleop.onedof.analysis.force_displacement.force_displacement`), or
        None when nothing moves in that window."""
        from flexteleop.onedof.analysis.force_displacement import force_displacement

        try:
            return force_displacement(self, t_start_s=0.5 * float(self.t_s[-1]))
        except ParameterError:  # no motion in the window: no slope
            return None

    def force_ratio_1(self) -> float | None:
        """Slope of ``fh`` on ``−fe`` over the second half of the run, dimensionless;
        None when the tissue force is constant there (free space, a held contact)."""
        if np.ptp(self.fe_N[self.t_s >= 0.5 * self.t_s[-1]]) == 0.0:
            return None
        fd = self.steady_slopes()
        return None if fd is None else float(fd.force_ratio)

    def settling_time_s(self, fraction: float) -> float:
        """First time after which ``|p − p_end| <= fraction |p_end|`` to the end, s
        (``inf``: never)."""
        from flexteleop.spatial.metrics import settling_time

        end = float(self.p_m[-1])
        return settling_time(self.t_s, self.p_m, end, fraction * abs(end))


class _Stats:
    def __init__(self) -> None:
        self.nfev = 0
        self.n_events = 0


def _integrate_contact(
    f: Callable[[float, FloatArray, float], FloatArray],
    t0: float,
    t1: float,
    z0: FloatArray,
    law: ContactLaw,
    stats: _Stats,
) -> FloatArray:
    """Integrate ``ż = f(t, z, fe)`` over [t0, t1] with a unilateral law, exactly switching.

    Within a regime, ``fe`` is the law's linear force clipped to push only (contact) or
    zero (free); a terminal event on ``q2 = surface`` restarts integration in the other
    regime. The event direction is tied to the regime, so a restart at the surface
    cannot re-trigger the event it starts on.
    """
    t, z = t0, np.array(z0, dtype=np.float64)
    delta0 = z[Q2] - law.surface
    contact = delta0 > 0.0 or (delta0 == 0.0 and z[DQ2] > 0.0)
    scale = max(1e-9, float(np.max(np.abs(z))))
    for _ in range(1000):
        def rhs(tt: float, zz: FloatArray, c: bool = contact) -> FloatArray:
            fe = min(0.0, -law.ke * (zz[Q2] - law.surface) - law.be * zz[DQ2]) if c else 0.0
            return f(tt, zz, fe)

        def surface_event(tt: float, zz: FloatArray) -> float:
            return float(zz[Q2] - law.surface)

        surface_event.terminal = True  # type: ignore[attr-defined]
        surface_event.direction = -1.0 if contact else 1.0  # type: ignore[attr-defined]
        sol = solve_ivp(rhs, (t, t1), z, method="DOP853", rtol=1e-10, atol=1e-13 * scale,
                        events=surface_event)
        stats.nfev += int(sol.nfev)
        if sol.status == 1 and sol.t_events[0].size:
            stats.n_events += 1
            t, z = float(sol.t_events[0][0]), np.array(sol.y_events[0][0])
            contact = not contact
            if t >= t1:
                return z
            continue
        if sol.status != 0:
            raise ConvergenceError(f"solve_ivp failed in a contact interval: {sol.message}")
        return np.asarray(sol.y[:, -1])
    raise ConvergenceError("more than 1000 contact switches in one grid interval")


def _check_inputs(
    params: TeleoperatorParams, environment: Environment1DOF, operator: OperatorForce
) -> ContactLaw:
    if not isinstance(params, TeleoperatorParams):
        raise ParameterError("params", f"must be TeleoperatorParams, got {type(params).__name__}")
    if not hasattr(environment, "contact_law"):
        raise ParameterError("environment", f"not an environment: {environment!r}")
    if not callable(operator):
        raise ParameterError("operator", f"not a force profile: {operator!r}")
    return environment.contact_law()


def _run(
    pam: PiecewiseAffineMap,
    z0: FloatArray,
    fh: FloatArray,
    t: FloatArray,
    law: ContactLaw,
    fallback: Callable[[int, FloatArray], FloatArray],
    progress: Progress | None,
    stride: int,
    phi_t: FloatArray | None = None,
) -> tuple[FloatArray, int]:
    """Advance from ``z0`` over the grid ``t``; return every ``stride``-th state and #switches.

    Works chunk by chunk in a reused buffer so that long, finely sampled runs (a digital
    controller at 100 kHz for minutes) only store the rows that are output; with
    ``stride == 1`` the chunks are written straight into the output. ``phi_t`` is
    ``pam.phi`` transposed per regime (C order), computed here when not given.
    """
    from flexteleop.onedof import _kernels  # numba is imported on first use, not with flexteleop

    if phi_t is None:
        phi_t = np.ascontiguousarray(pam.phi.transpose(0, 2, 1))
    n = t.size - 1
    out = np.empty((n // stride + 1, z0.size))
    out[0] = z0
    chunk = min(n, max(2000, min(200_000, n // 20)))
    chunk = max(stride, (chunk // stride) * stride)
    direct = stride == 1 and not _TODAYS_PATH
    buf = out if direct else np.empty((chunk + 1, z0.size))
    k, n_switch, z_cur = 0, 0, z0
    while k < n:
        m = min(chunk, n - k)
        if direct:
            buf = out[k: k + m + 1]  # row 0 is z_cur already
        else:
            buf[0] = z_cur
        fh_c = np.ascontiguousarray(fh[k: k + m + 1])
        j = 0
        while j < m:
            kernel, maps = ((_kernels.run_piecewise_affine, pam.phi) if _TODAYS_PATH
                            else (_kernels.run_piecewise_affine_t, phi_t))
            jj, status = kernel(
                maps, pam.g0, pam.g1, pam.g, fh_c, buf, j, m, Q2, DQ2,
                law.unilateral, law.ke, law.be, law.surface, DIVERGENCE_BOUND, 6,
            )
            if status == _kernels.DIVERGED:
                raise SimulationDivergedError(
                    "simulation diverged: closed loop unstable", t[k + jj + 1])
            if status == _kernels.SWITCH:
                znew = fallback(k + jj, buf[jj])
                if not np.all(np.isfinite(znew)) or np.max(np.abs(znew[:6])) > DIVERGENCE_BOUND:
                    raise SimulationDivergedError(
                        "simulation diverged in a contact interval", t[k + jj + 1])
                buf[jj + 1] = znew
                n_switch += 1
                jj += 1
            j = jj
        if not direct:
            # buffer rows 1..m whose global index k + r is a multiple of stride
            rows = np.arange(stride - k % stride, m + 1, stride)
            out[(k + rows) // stride] = buf[rows]
        z_cur = buf[m].copy()
        k += m
        if progress is not None:
            progress(k / n)
    return out, n_switch


def _rows_times(z: FloatArray, k: FloatArray) -> FloatArray:
    """``z @ k.T`` for a long ``z`` (shape (n, m)) and a small ``k`` (shape (p, m)).

    ``einsum`` loops in C on the calling thread; a BLAS product of this shape wakes
    OpenBLAS's threads, which on a loaded machine costs more than the whole run
    (``_TODAYS_PATH`` keeps the BLAS product).
    """
    if _TODAYS_PATH:
        return np.asarray(z @ k.T)
    return np.einsum("ij,kj->ik", z, k)


@dataclass(frozen=True)
class _Setup:
    """What a run needs from its loop, independent of the operator and the duration:
    the plant, the closed loop, its per-step maps, the controller's initial state and
    the spectral radius of the maps. Cached per (spec, contact law, step)."""

    plant: Plant1DOF
    loop: ContinuousClosedLoop | DigitalClosedLoop
    pam: PiecewiseAffineMap
    xi0: FloatArray
    rho: float
    phi_t: FloatArray


#: Setups of recent loops (``_setup``); a campaign or a benchmark repeats the same loop
#: with other operators or durations, and the matrix exponentials are then not redone.
_SETUP_CACHE: OrderedDict[Any, _Setup] = OrderedDict()
_SETUP_CACHE_SIZE = 64
#: On: the simulator as it was before the campaign speed-up (the benchmark's in-run
#: reference, ``flexteleop.bench.onedof.todays_path``): no setup cache, the row-by-row
#: kernel through a separate buffer. Results are the same either way.
_TODAYS_PATH = False


def _build_setup(spec: LoopSpec, law: ContactLaw, h: float | None) -> _Setup:
    plant = Plant1DOF(spec.params)
    ctrl = spec.make_controller()
    x0 = np.zeros(6)
    loop: ContinuousClosedLoop | DigitalClosedLoop
    if h is not None:
        loop = continuous_closed_loop(plant, ctrl)
        pam = loop.discretize(law, h)
        xi0 = np.asarray(ctrl.initial_state(measure(x0, plant.A @ x0)), dtype=np.float64)
    else:
        loop = digital_closed_loop(plant, ctrl)
        pam = loop.discretize(law)
        xi0 = loop.E @ x0
    # A bilateral law has one regime: both maps are the same matrix.
    maps = pam.phi[1:] if not law.unilateral else pam.phi
    rho = max(float(np.max(np.abs(np.linalg.eigvals(phi)))) for phi in maps)
    phi_t = np.ascontiguousarray(pam.phi.transpose(0, 2, 1))
    for arr in (pam.phi, pam.g0, pam.g1, pam.g, xi0, phi_t):
        arr.setflags(write=False)  # shared between runs through the cache
    return _Setup(plant, loop, pam, xi0, rho, phi_t)


def _setup(spec: LoopSpec, law: ContactLaw, h: float | None) -> _Setup:
    """The (cached) setup of ``spec`` with contact law ``law`` and step ``h`` (s;
    None: the digital controller's period)."""
    if _TODAYS_PATH:
        return _build_setup(spec, law, h)
    try:
        key = (spec, law, h)
        hit = _SETUP_CACHE.get(key)
    except TypeError:  # an unhashable user environment or controller: no caching
        return _build_setup(spec, law, h)
    if hit is not None:
        _SETUP_CACHE.move_to_end(key)
        return hit
    setup = _build_setup(spec, law, h)
    _SETUP_CACHE[key] = setup
    if len(_SETUP_CACHE) > _SETUP_CACHE_SIZE:
        _SETUP_CACHE.popitem(last=False)
    return setup


@dataclass(frozen=True)
class SimulationPlan:
    """What :func:`check_simulation_1dof` found: the run :func:`simulate_1dof` will make.

    Attributes
    ----------
    law : ContactLaw
        The environment's contact law.
    step_s : float
        Grid step, s: ``output_dt_s`` (continuous) or one period (digital).
    n_steps : int
        Grid steps of the run.
    stride : int
        Periods per output sample (digital; 1 in continuous time).
    """

    law: ContactLaw
    step_s: float
    n_steps: int
    stride: int


def check_simulation_1dof(spec: LoopSpec, operator: OperatorForce, *, duration_s: float,
                          output_dt_s: float | None = None) -> SimulationPlan:
    """Every check :func:`simulate_1dof` makes before it computes anything.

    Cheap (no closed loop is built), so a campaign can ask it of every case when it
    loads.

    Raises
    ------
    ParameterError
        What :func:`simulate_1dof` would raise for these settings.
    """
    if not isinstance(spec, LoopSpec):
        raise ParameterError("spec", f"must be a LoopSpec, got {type(spec).__name__}")
    if spec.environment is None:
        raise ParameterError("environment", "the spec has no environment; give "
                             "LoopSpec(..., environment=LinearSpring(500.0)) or FreeSpace1DOF()")
    rate_hz = spec.rate_hz
    if rate_hz is not None and rate_hz > MAX_SIMULATION_RATE_HZ:
        raise ParameterError(
            "rate_hz", f"the time simulation is accurate up to {MAX_SIMULATION_RATE_HZ:g} Hz "
            f"(rounding of backward differences of positions), got {rate_hz:g} Hz; the "
            "linear analysis (flexteleop analyze digital-stability) holds at any rate")
    law = _check_inputs(spec.params, spec.environment, operator)
    duration = check_positive("duration_s", duration_s)
    if rate_hz is None:
        h = 1e-3 if output_dt_s is None else check_positive("output_dt_s", output_dt_s)
        n = int(math.floor(duration / h + 1e-9))
        if n < 1:
            raise ParameterError("duration_s", f"shorter than one output step ({h} s)")
        check_allocation("duration_s", n + 1, 2 * len(_COLUMNS),
                         hint="shorten duration_s or raise output_dt_s")
        return SimulationPlan(law, h, n, 1)
    period = 1.0 / rate_hz
    stride = 1
    if output_dt_s is not None:
        ratio = check_positive("output_dt_s", output_dt_s) / period
        stride = round(ratio)
        if stride < 1 or abs(ratio - stride) > 1e-6 * max(1.0, stride):
            raise ParameterError("output_dt_s", "must be a whole number of periods")
    n = int(math.floor(duration * rate_hz + 1e-9))
    if n < 1:
        raise ParameterError("duration_s", f"shorter than one period ({period} s)")
    check_allocation("rate_hz", n + 1, 2 + math.ceil(2 * len(_COLUMNS) / stride),
                     hint="lower rate_hz, shorten duration_s or raise output_dt_s")
    return SimulationPlan(law, period, n, stride)


def simulate_1dof(
    spec: LoopSpec,
    operator: OperatorForce,
    *,
    duration_s: float,
    output_dt_s: float | None = None,
    progress: Progress | None = None,
) -> SimulationResult:
    """Simulate plant + environment + operator + controller from rest at zero.

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller, timing (continuous, or digital with its delay) and the
        environment (e.g. :class:`~flexteleop.onedof.LinearSpring`, the paper's ``ke``).
    operator : OperatorForce
        ``fh(t)``, N.
    duration_s : float
        Simulated time, s (> 0). The run ends at the last grid point <= duration_s.
    output_dt_s : float or None
        Output (and, in continuous time, integration grid) step, s. Default 1 ms
        (continuous) or one period (digital; must then be a whole number of periods).
    progress : callable(fraction) or None
        Called with the completed fraction in [0, 1] during the run.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ParameterError, UnknownNameError
        Bad settings.
    SimulationDivergedError
        The closed loop blew up; ``time_s`` says when.

    Examples
    --------
    >>> from flexteleop.onedof import LinearSpring, Constant
    >>> from flexteleop.onedof import LoopSpec
    >>> r = simulate_1dof(LoopSpec(environment=LinearSpring(500.0)), Constant(1.0),
    ...                   duration_s=20.0, output_dt_s=0.01)
    >>> round(float(r.fh_N[-1] / r.p_m[-1]), 3)   # 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))
    714.286
    """
    wall0 = time.perf_counter()
    plan = check_simulation_1dof(spec, operator, duration_s=duration_s,
                                 output_dt_s=output_dt_s)
    law, n, stride, rate_hz = plan.law, plan.n_steps, plan.stride, spec.rate_hz
    stats = _Stats()

    if rate_hz is None:
        h = plan.step_s
        setup = _setup(spec, law, h)
        cl, pam = setup.loop, setup.pam
        assert isinstance(cl, ContinuousClosedLoop)
        t = np.arange(n + 1, dtype=np.float64) * np.float64(h)
        fh = np.asarray(operator(t), dtype=np.float64)
        z0 = np.concatenate([np.zeros(6), setup.xi0])

        def f_cont(tt: float, zz: FloatArray, fe: float, k: int) -> FloatArray:
            fh_t = fh[k] + (fh[k + 1] - fh[k]) * (tt - t[k]) / h  # the FOH model of fh
            return cl.Az @ zz + cl.bh * fh_t + cl.be * fe

        def fallback(k: int, zk: FloatArray) -> FloatArray:
            return _integrate_contact(lambda tt, zz, fe: f_cont(tt, zz, fe, k),
                                      t[k], t[k + 1], zk, law, stats)

        z, n_switch = _run(pam, z0, fh, t, law, fallback, progress, 1, setup.phi_t)
        t_out, fh_out = t, fh
        x = z[:, :6]
        fe = law.force(x[:, Q2], x[:, DQ2]) + 0.0  # no negative zeros in files
        u = _rows_times(z, cl.Ku) + np.outer(fh, cl.kuh) + np.outer(fe, cl.kue)
    else:
        period = plan.step_s
        setup = _setup(spec, law, None)
        dcl, pam = setup.loop, setup.pam
        assert isinstance(dcl, DigitalClosedLoop)
        lti = dcl.controller
        t = np.arange(n + 1, dtype=np.float64) * np.float64(period)
        fh = np.asarray(operator(t), dtype=np.float64)
        z0 = np.concatenate([np.zeros(6), setup.xi0])
        a_p, b_p = setup.plant.A, setup.plant.B

        def fallback(k: int, zk: FloatArray) -> FloatArray:
            u_k = dcl.Ku @ zk  # held over the period (ZOH)
            x_k, xi_k = zk[:6], zk[6:]

            def f_plant(tt: float, xx: FloatArray, fe: float) -> FloatArray:
                fh_t = fh[k] + (fh[k + 1] - fh[k]) * (tt - t[k]) / period
                return a_p @ xx + b_p @ np.array([u_k[0], u_k[1], fh_t, fe])

            x_next = _integrate_contact(f_plant, t[k], t[k + 1], x_k, law, stats)
            xi_next = lti.A @ xi_k + lti.B @ x_k[list(POSITIONS)]
            return np.concatenate([x_next, xi_next])

        z, n_switch = _run(pam, z0, fh, t, law, fallback, progress, stride, setup.phi_t)
        t_out, fh_out = t[::stride], fh[::stride]
        x = z[:, :6]
        fe = law.force(x[:, Q2], x[:, DQ2]) + 0.0  # no negative zeros in files
        u = _rows_times(z, dcl.Ku)

    rho = setup.rho
    msg = "success"
    if rho > 1.0 + 1e-9 and not law.unilateral:
        msg = f"finished, but the closed loop is unstable (spectral radius {rho:.6g} > 1)"
    return SimulationResult(
        t_s=t_out, p_m=x[:, P], v_m_s=x[:, DP], q1_m=x[:, Q1], v1_m_s=x[:, DQ1],
        q2_m=x[:, Q2], v2_m_s=x[:, DQ2], fh_N=fh_out, fe_N=fe, fm_N=u[:, 0], fs_N=u[:, 1],
        status=0, message=msg, controller=spec.controller_name,
        rate_hz=rate_hz, delay_s=spec.delay_s, derivative=spec.derivative, spectral_radius=rho,
        n_steps=n, n_switch_intervals=n_switch, n_events=stats.n_events, nfev=stats.nfev,
        wall_time_s=time.perf_counter() - wall0,
    )
