"""Benchmark suite ``teleop-1dof``: a 10 s paper run (fh = 2 sin(πt) N, ke = 500 N/m).

Rows:

* continuous proposed controller on the 1 ms output grid (exact discretisation + numba)
  against scipy ``solve_ivp`` (Radau, analytic Jacobian, rtol 1e-8) integrating the
  *same* continuous closed-loop matrices to the same output times;
* digital proposed controller at 1 kHz. The paper's gains are unstable at 1 kHz (they
  need > 5.3 kHz, see the fig3 report), so this row uses kc2 = 50 N·s/m (spectral
  radius 0.998); reference: the per-tick Python path (``controller.step()`` + exact
  plant step) that a real-time loop would run;
* digital proposed controller with the paper's gains at 10 kHz (stable);
* the 1 kHz run against **the simulator as it was before its speed-up** (kept as the
  in-run reference: ``scipy.linalg.expm`` for every discretisation, nothing cached
  between runs, the row-by-row kernel), once for a loop seen before (a campaign's
  repeats: the cached setup) and once for a new loop every call (another stiffness
  each time: exponentials redone, with :func:`flexteleop.onedof._expm.expm_small`).
  Target 2 ms (5000x real time). ``scipy.linalg.expm`` runs scipy's bundled
  OpenBLAS, whose threads cost 5-20 ms per 13x13 exponential on a loaded machine; in
  single-threaded worker processes (campaigns) both paths are close.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Iterator

import numpy as np
import scipy.linalg
from scipy.integrate import solve_ivp

from flexteleop.bench.registry import BenchRow, register_suite, time_call
from flexteleop.onedof.closed_loop import continuous_closed_loop, digital_closed_loop
from flexteleop.onedof.controllers.base import make_controller
from flexteleop.onedof.environment import LinearSpring
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.plant import Plant1DOF
from flexteleop.onedof.sensor import measure_positions
from flexteleop.onedof.simulate import simulate_1dof
from flexteleop.onedof.spec import LoopSpec
from flexteleop.operators import Sinusoid

DURATION_S = 10.0


def _solve_ivp_reference(params: TeleoperatorParams, env: LinearSpring, op: Sinusoid) -> None:
    cl = continuous_closed_loop(Plant1DOF(params), make_controller("proposed", params))
    a, bh, b0 = cl.with_contact(env.ke, 0.0, env.surface)
    t_eval = np.arange(int(DURATION_S * 1000) + 1) * 1e-3
    omega, amp = op.omega, op.amplitude
    solve_ivp(lambda t, z: a @ z + bh * (amp * np.sin(omega * t)) + b0, (0.0, DURATION_S),
              np.zeros(a.shape[0]), method="Radau", jac=lambda t, z: a, t_eval=t_eval,
              rtol=1e-8, atol=1e-12)


def _step_loop(params: TeleoperatorParams, env: LinearSpring, op: Sinusoid, rate: float) -> None:
    ctrl = make_controller("proposed", params, rate_hz=rate)
    dcl = digital_closed_loop(Plant1DOF(params), ctrl)
    phi, gu, g0, g1, g = dcl.plant_step(env.ke, 0.0, env.surface)
    n = int(DURATION_S * rate)
    t = np.arange(n + 1) / rate
    fh = op(t)
    x = np.zeros(6)
    ctrl.reset()
    for k in range(n):
        u = np.array(ctrl.step(measure_positions(x)))
        x = phi @ x + gu @ u + g0 * fh[k] + g1 * fh[k + 1] + g


@contextlib.contextmanager
def todays_path() -> Iterator[None]:
    """Run the simulator as before the speed-up: scipy's expm, no setup cache, the
    row-by-row kernel through a buffer (``simulate._TODAYS_PATH``)."""
    from flexteleop.onedof import closed_loop, simulate

    saved = closed_loop._expm, simulate._TODAYS_PATH
    closed_loop._expm, simulate._TODAYS_PATH = scipy.linalg.expm, True
    try:
        yield
    finally:
        closed_loop._expm, simulate._TODAYS_PATH = saved


def _todays_run(spec: LoopSpec, op: Sinusoid) -> None:
    with todays_path():
        simulate_1dof(spec, op, duration_s=DURATION_S)


_OLD_SIMULATOR = "the simulator before its speed-up (nothing cached, scipy expm)"


@register_suite("teleop-1dof", "the 1-DOF teleoperator: 10 s of simulated paper run, "
                "continuous and digital, against scipy and a plain Python loop")
def suite(repeats: int) -> list[BenchRow]:
    """Time the 10 s paper runs (see module docstring)."""
    paper = TeleoperatorParams.paper()
    slow_ok = paper.with_overrides({"kc2": 50.0})
    env, op = LinearSpring(500.0), Sinusoid(2.0, 0.5)
    rows = []
    ours = time_call(lambda: simulate_1dof(
        LoopSpec.from_options(paper, environment=env),
        op, duration_s=DURATION_S), repeats)
    ref = time_call(lambda: _solve_ivp_reference(paper, env, op), max(1, repeats // 10), 1)
    rows.append(BenchRow("teleop-1dof", "continuous proposed, paper gains, 10 s", ours,
                         "scipy solve_ivp (Radau) on the same equations", ref, 5e-3))
    ours = time_call(lambda: simulate_1dof(
        LoopSpec.from_options(slow_ok, rate_hz=1000.0, environment=env),
        op, duration_s=DURATION_S), repeats)
    ref = time_call(lambda: _step_loop(slow_ok, env, op, 1000.0), max(1, repeats // 10), 1)
    rows.append(BenchRow("teleop-1dof", "digital 1 kHz proposed, kc2=50, 10 s", ours,
                         "the same loop stepped tick by tick in Python", ref, 5e-3))
    ours = time_call(lambda: simulate_1dof(
        LoopSpec.from_options(paper, rate_hz=10_000.0, environment=env),
        op, duration_s=DURATION_S), repeats)
    rows.append(BenchRow("teleop-1dof", "digital 10 kHz proposed, paper gains, 10 s", ours,
                         target_s=5e-2))
    spec_1k = LoopSpec.from_options(slow_ok, rate_hz=1000.0, environment=env)
    ours = time_call(lambda: simulate_1dof(spec_1k, op, duration_s=DURATION_S), repeats)
    ref = time_call(lambda: _todays_run(spec_1k, op), repeats)
    rows.append(BenchRow("teleop-1dof", "digital 1 kHz, kc2=50, 10 s, loop seen before", ours,
                         _OLD_SIMULATOR, ref, 2e-3))
    # a new stiffness every call: the setup (exponentials, eigenvalues) is redone
    kes = itertools.count()

    def fresh() -> LoopSpec:
        return LoopSpec.from_options(slow_ok, rate_hz=1000.0,
                                     environment=LinearSpring(500.0 + 1e-6 * next(kes)))

    ours = time_call(lambda: simulate_1dof(fresh(), op, duration_s=DURATION_S), repeats)
    ref = time_call(lambda: _todays_run(fresh(), op), repeats)
    rows.append(BenchRow("teleop-1dof", "digital 1 kHz, kc2=50, 10 s, new loop each call", ours,
                         _OLD_SIMULATOR, ref, 2e-3))
    return rows
