"""The 1-DOF teleoperator in the roles of the one loop (:func:`~flexteleop.runtime.run_loop`).

* :class:`OneDofSlave` (the plant): the flexible slave of eq. (1) with its environment,
  advanced **exactly** over one period with the slave force ``fs`` held (zero-order
  hold), by the matrix exponential of :func:`flexteleop.onedof.closed_loop.discretize_foh`
  per contact regime. A unilateral environment that changes regime within a period is
  integrated over that period by ``solve_ivp`` with a terminal event on the surface, as
  :func:`~flexteleop.onedof.simulate_1dof` does.
* :class:`OneDofMaster`: the master of eq. (2) on the x axis, pushed by the operator's
  ``fh(t)`` (first-order hold between ticks, as the fast simulator) and the master force
  ``fm`` held over the period. Its time is the loop's clock.
* :class:`OneDofSensor` reads the slave's positions ``q1, q2`` (never a force).
* :class:`OneDofController` feeds ``Measurement(p, q1, q2)`` to a digital controller's
  ``step(meas)`` and answers with a :class:`OneDofCommand` (``fm`` on the master's x axis,
  ``fs`` for the slave).
* :class:`OneDofRecorder` stores the run (ground truth) in preallocated arrays.

:func:`simulate_1dof_loop` runs them together on a simulated clock and returns the same
:class:`~flexteleop.onedof.SimulationResult` as :func:`~flexteleop.onedof.simulate_1dof`,
which it agrees with (``tests/runtime/test_runtime_loop.py``). The master and slave
blocks of the plant matrix are uncoupled (they interact only through ``fm`` and ``fs``),
so discretising them apart is exact.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexteleop._validation import check_positive
from flexteleop.core.interfaces import Array, Clock, MasterReading
from flexteleop.errors import ParameterError, SimulationDivergedError
from flexteleop.onedof.closed_loop import discretize_foh
from flexteleop.onedof.controllers.base import ControllerBase, Measurement
from flexteleop.onedof.environment import ContactLaw, Environment1DOF
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.plant import DP, DQ1, DQ2, FE, FH, FM, FS, Q1, Q2, P, Plant1DOF
from flexteleop.onedof.spec import Digital, LoopSpec
from flexteleop.operators import OperatorForce
from flexteleop.runtime.clock import SimulatedClock
from flexteleop.runtime.loop import run_loop

__all__ = [
    "OneDofCommand",
    "OneDofController",
    "OneDofMaster",
    "OneDofReading",
    "OneDofRecorder",
    "OneDofSensor",
    "OneDofSlave",
    "simulate_1dof_loop",
]

_BOUND = 1e3  # m or m/s: as flexteleop.onedof.simulate.DIVERGENCE_BOUND
#: The slave's and the master's components of the plant state (docs/conventions.md).
_SLAVE = [Q1, Q2, DQ1, DQ2]
_MASTER = [P, DP]


@dataclass(frozen=True)
class OneDofReading:
    """What the slave's sensors give: time ``t`` (s), actuator ``q1`` and tip ``q2`` (m)."""

    t: float
    q1: float
    q2: float


@dataclass(frozen=True)
class OneDofCommand:
    """A 1-DOF controller's output: ``fm`` for the master, ``fs`` for the slave (N)."""

    t: float
    fm: float
    fs: float

    @property
    def master_force(self) -> Array:
        """``[fm, 0, 0]``, N (the 1-DOF master is the x axis)."""
        return np.array([self.fm, 0.0, 0.0])

    @property
    def slave_command(self) -> float:
        """``fs``, N, held over the next period."""
        return self.fs


class OneDofSlave:
    """The flexible slave of eq. (1), state ``[q1, q2, q̇1, q̇2]``, in its environment.

    Parameters
    ----------
    params : TeleoperatorParams
        Slave parameters (``m1, c1, m2, c2, kl``).
    environment : Environment1DOF
        Its contact law ``fe(q2, q̇2)`` (linear, or unilateral piecewise linear).
    state : array_like, shape (4,), optional
        Initial ``[q1, q2, q̇1, q̇2]``, m and m/s (default rest at 0); the slave's
        components of the plant state, in its order.
    """

    def __init__(self, params: TeleoperatorParams, environment: Environment1DOF,
                 state: Any = None) -> None:
        if not isinstance(params, TeleoperatorParams):
            raise ParameterError("params", f"must be TeleoperatorParams, got {type(params)}")
        if not hasattr(environment, "contact_law"):
            raise ParameterError("environment", f"not an environment: {environment!r}")
        self.params = params
        self.law: ContactLaw = environment.contact_law()
        self._plant = Plant1DOF(params)
        x = np.zeros(4) if state is None else np.asarray(state, dtype=np.float64)
        if x.shape != (4,) or not np.all(np.isfinite(x)):
            raise ParameterError("state", f"must be 4 finite values, got {state!r}")
        self.x = x.copy()
        self._maps: dict[float, list[tuple[Array, Array, Array]]] = {}
        self.n_switch_intervals = 0
        self.n_events = 0
        self.elapsed_s = 0.0  # (only to say when in an error message)

    def _regimes(self, dt: float) -> list[tuple[Array, Array, Array]]:
        maps = self._maps.get(dt)
        if maps is None:
            law = self.law
            laws = [(law.ke, law.be, law.surface)] * 2
            if law.unilateral:
                laws[0] = (0.0, 0.0, 0.0)
            maps = []
            for ke, be, surface in laws:
                a, b, g = self._plant.with_environment(ke, be, surface)
                a_s = a[np.ix_(_SLAVE, _SLAVE)]
                bc = np.column_stack([b[_SLAVE, FS], g[_SLAVE]])
                phi, _, _, gc = discretize_foh(a_s, np.zeros(4), bc, dt)
                maps.append((phi, gc[:, 0].copy(), gc[:, 1].copy()))
            self._maps[dt] = maps
        return maps

    def _regime(self, x: Array) -> int:
        return 1 if self.law.in_linear_contact(float(x[1]), float(x[3])) else 0

    def advance(self, command: float, dt: float) -> None:
        """Hold ``fs = command`` (N) for ``dt`` seconds; exact within a contact regime.

        Raises
        ------
        SimulationDivergedError
            Non-finite state, or a position/velocity beyond 1e3 (SI).
        """
        fs = float(command)
        r = self._regime(self.x)
        phi, g_fs, g_0 = self._regimes(dt)[r]
        x_new = phi @ self.x + g_fs * fs + g_0
        if self.law.unilateral and self._regime(x_new) != r:
            x_new = self._switching_interval(fs, dt)
        a, b, c, d = (float(v) for v in x_new)
        if not (abs(a) <= _BOUND and abs(b) <= _BOUND and abs(c) <= _BOUND
                and abs(d) <= _BOUND):  # (False for NaN too)
            raise SimulationDivergedError("1-DOF slave diverged", self.elapsed_s + dt)
        self.x = x_new
        self.elapsed_s += dt

    def _switching_interval(self, fs: float, dt: float) -> Array:
        # the same event-located integration as the fast simulator's fallback
        from flexteleop.onedof.simulate import _integrate_contact, _Stats

        a_p, b_p = self._plant.A, self._plant.B
        stats = _Stats()

        w = np.zeros(4)
        w[FS] = fs

        def f(tt: float, zz: Array, fe: float) -> Array:
            w[FE] = fe
            return a_p @ zz + b_p @ w

        z0 = np.zeros(6)  # the master's part stays at rest (no fm, no fh)
        z0[_SLAVE] = self.x
        z1 = _integrate_contact(f, 0.0, dt, z0, self.law, stats)
        self.n_switch_intervals += 1
        self.n_events += stats.n_events
        return np.asarray(z1[_SLAVE], dtype=np.float64)

    def tip_force(self) -> float:
        """Force the environment applies to the tip, ``fe``, N."""
        return float(self.law.force(self.x[1], self.x[3])) + 0.0

    def positions(self) -> tuple[float, float]:
        """``(q1, q2)``, m."""
        return float(self.x[0]), float(self.x[1])


class OneDofMaster:
    """The master of eq. (2), ``m p̈ + c ṗ = fm + fh``, on the x axis.

    Parameters
    ----------
    params : TeleoperatorParams
        Master parameters (``m, c``).
    operator : OperatorForce
        ``fh(t)``, N, first-order hold between ticks.
    clock : Clock
        The loop's clock (``now()`` is the time of the current tick).
    position, velocity : float
        Initial ``p`` (m) and ``ṗ`` (m/s).
    """

    def __init__(self, params: TeleoperatorParams, operator: OperatorForce, clock: Clock, *,
                 position: float = 0.0, velocity: float = 0.0) -> None:
        if not callable(operator):
            raise ParameterError("operator", f"not a force profile: {operator!r}")
        self.params = params
        self.operator = operator
        self.clock = clock
        self.x = np.array([float(position), float(velocity)])
        self._maps: dict[float, tuple[Array, Array, Array, Array]] = {}
        self.fh_now = float(operator(0.0))

    def read(self) -> MasterReading:
        """``p`` on the x axis, m."""
        self.fh_now = float(self.operator(self.clock.now()))
        return MasterReading(self.clock.now(), np.array([self.x[0], 0.0, 0.0]))

    def velocity(self) -> float:
        """``ṗ``, m/s (ground truth, not for the controller)."""
        return float(self.x[1])

    def advance(self, force: Array, dt: float) -> None:
        """Hold ``fm = force[0]`` (N) for ``dt`` s; ``fh`` linear between its tick values."""
        maps = self._maps.get(dt)
        if maps is None:
            plant = Plant1DOF(self.params)
            a, b = plant.A, plant.B
            maps = discretize_foh(a[np.ix_(_MASTER, _MASTER)], b[_MASTER, FH],
                                  b[_MASTER, FM][:, None], dt)
            self._maps[dt] = maps
        phi, g0, g1, gc = maps
        t0 = self.clock.now()
        fh0, fh1 = float(self.operator(t0)), float(self.operator(t0 + dt))
        self.x = phi @ self.x + g0 * fh0 + g1 * fh1 + gc[:, 0] * float(force[0])


class OneDofSensor:
    """Reads ``q1`` (actuator encoder) and ``q2`` (tip shape sensor) of a :class:`OneDofSlave`.

    Parameters
    ----------
    clock : Clock
        Stamps the readings.
    """

    def __init__(self, clock: Clock) -> None:
        self.clock = clock

    def read(self, plant: OneDofSlave) -> OneDofReading:
        """Positions of the slave, m."""
        q1, q2 = plant.positions()
        return OneDofReading(self.clock.now(), q1, q2)


class OneDofController:
    """A digital 1-DOF controller (``step(Measurement) -> (fm, fs)``) in the loop's role.

    Parameters
    ----------
    controller : ControllerBase
        A digital controller (``rate_hz`` given); its communication delay is its own.
    """

    def __init__(self, controller: ControllerBase) -> None:
        if not controller.is_digital:
            raise ParameterError("controller", "the loop needs a digital controller (rate_hz)")
        self.controller = controller
        self.rate_hz = float(controller.rate_hz)  # type: ignore[arg-type]

    def reset(self, reading: OneDofReading, master: MasterReading) -> None:
        """Forget the past (the next step is tick 0)."""
        self.controller.reset()

    def step(self, reading: OneDofReading, master: MasterReading) -> OneDofCommand:
        """``Measurement(p, q1, q2)`` -> ``(fm, fs)``."""
        meas = Measurement(p=float(master.position[0]), q1=reading.q1, q2=reading.q2)
        fm, fs = self.controller.step(meas)
        return OneDofCommand(reading.t, fm, fs)


class OneDofRecorder:
    """Ground truth of a 1-DOF run, preallocated (a loop Recorder).

    ``x`` (n, 6) holds the plant state ``[p, q1, q2, ṗ, q̇1, q̇2]`` (the order of
    :mod:`flexteleop.onedof.plant`); ``f`` (n, 4) holds ``fh, fe, fm, fs``, N.
    The master's velocity and ``fh`` are read from a :class:`OneDofMaster` when the
    master is one (zero otherwise).
    """

    def __init__(self, n_ticks: int, master: Any = None) -> None:
        self.x = np.zeros((n_ticks, 6))
        self.f = np.zeros((n_ticks, 4))  # fh, fe, fm, fs
        self.master = master

    def record(self, k: int, t: float, master: MasterReading, reading: OneDofReading,
               command: OneDofCommand, plant: OneDofSlave) -> None:
        """Row ``k``."""
        row = self.x[k]
        row[P] = master.position[0]
        row[_SLAVE] = plant.x
        f = self.f[k]
        if isinstance(self.master, OneDofMaster):
            row[DP] = self.master.x[1]
            f[0] = self.master.fh_now
        f[1] = plant.tip_force()
        f[2] = command.fm
        f[3] = command.fs


def simulate_1dof_loop(
    spec: LoopSpec,
    operator: OperatorForce,
    *,
    duration_s: float,
) -> Any:
    """Simulate the digital 1-DOF teleoperator tick by tick through :func:`run_loop`.

    Same model, inputs and output as :func:`~flexteleop.onedof.simulate_1dof` for a
    digital spec (its fast path runs the closed-loop matrices in a compiled kernel; this
    one runs the controller's ``step`` in Python, as the real-time runtime does).

    Parameters
    ----------
    spec : LoopSpec
        Parameters, controller, digital timing (rate and delay) and environment.
    operator : OperatorForce
        ``fh(t)``, N.
    duration_s : float
        s; the run ends at the last tick <= duration_s.

    Returns
    -------
    SimulationResult
        Time series at every tick (``t_s = k / rate_hz``).

    Raises
    ------
    ParameterError
        Not a digital spec, no environment, or a bad duration.
    """
    from flexteleop.onedof.simulate import SimulationResult

    wall0 = time.perf_counter()
    spec = LoopSpec.check(spec)
    if not isinstance(spec.timing, Digital):
        raise ParameterError("spec", "the loop runs a digital controller (give rate_hz)")
    if spec.environment is None:
        raise ParameterError("environment", "the spec has no environment")
    rate = spec.timing.rate_hz
    duration = check_positive("duration_s", duration_s)
    n = int(math.floor(duration * rate + 1e-9))
    if n < 1:
        raise ParameterError("duration_s", f"shorter than one period ({1.0 / rate} s)")
    ctrl = spec.make_controller()
    clock = SimulatedClock(1.0 / rate)
    master = OneDofMaster(spec.params, operator, clock)
    slave = OneDofSlave(spec.params, spec.environment)
    rec = OneDofRecorder(n + 1, master)
    run_loop(master=master, sensor=OneDofSensor(clock), plant=slave,
             controller=OneDofController(ctrl), clock=clock, n_ticks=n + 1, recorder=rec)
    x, f = rec.x, rec.f
    return SimulationResult(
        t_s=np.arange(n + 1, dtype=np.float64) * np.float64(1.0 / rate),
        p_m=x[:, P], v_m_s=x[:, DP], q1_m=x[:, Q1], v1_m_s=x[:, DQ1], q2_m=x[:, Q2],
        v2_m_s=x[:, DQ2], fh_N=f[:, 0], fe_N=f[:, 1], fm_N=f[:, 2], fs_N=f[:, 3],
        status=0, message="success (tick-by-tick loop)", controller=spec.controller_name,
        rate_hz=rate, delay_s=spec.delay_s, derivative=spec.derivative, n_steps=n,
        n_switch_intervals=slave.n_switch_intervals, n_events=slave.n_events,
        wall_time_s=time.perf_counter() - wall0,
    )
