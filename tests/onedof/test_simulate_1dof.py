"""simulate_1dof: signs, cross-checks with solve_ivp and the step path, convergence, errors."""

import math

import numpy as np
import pytest
from tests.oracles.onedof_paper import (
    PAPER_SEC_III,
    Contact,
    simulate_digital_reference,
    simulate_reference,
)

from flexteleop import (
    ParameterError,
    SimulationDivergedError,
    TeleoperatorParams,
    UnknownNameError,
)
from flexteleop.onedof import (
    Constant,
    FreeSpace1DOF,
    KelvinVoigt,
    LinearSpring,
    LoopSpec,
    Plant1DOF,
    Ramp,
    Sinusoid,
    UnilateralSpring,
    digital_closed_loop,
    measure_positions,
    simulate_1dof,
)
from flexteleop.onedof.analysis.steady_state import analytic_steady_state
from flexteleop.onedof.controllers import make_controller
from flexteleop.onedof.plant import DQ2, Q2, P

PAPER = TeleoperatorParams.paper()
# Softer master gains (and a little tip damping): stable at 2 kHz even with a 4-sample
# delay (spectral radius < 1, checked in tests/analysis), so the digital controller can
# be studied at rates where its discretisation error is far above round-off.
SOFT = PAPER.with_overrides({"kc1": 1000.0, "kc2": 20.0, "c2": 1.0})
SPRING = LinearSpring(500.0)


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_pushing_in_presses_the_tip_into_the_tissue(controller):
    # 600 s: the conventional loop leaves the tip resonance almost undamped (tau = 85 s)
    r = simulate_1dof(
        LoopSpec.from_options(PAPER, controller=controller, environment=SPRING),
        Constant(1.0), duration_s=600.0, output_dt_s=0.1)
    assert r.success and r.fh_N[-1] == 1.0
    assert r.p_m[-1] > 0 and r.q2_m[-1] > 0  # positive = into the environment
    assert r.fe_N[-1] < 0  # environment pushes back on the tip
    assert r.fs_N[-1] > 0  # slave actuator pushes the same way as the operator
    assert r.fm_N[-1] == pytest.approx(-1.0, rel=1e-4)  # master resists: fh = -fm


def test_the_papers_values_are_the_defaults():
    assert PAPER.as_dict() == PAPER_SEC_III


def _compare_with_reference(k, env, contact, op, fh, controller, derivative, duration, rtol,
                            corners=(), output_dt_s=None, fs_rtol=None):
    """The fast path on (params ``k``, ``env``, ``op``) against the paper-only oracle on
    (``k``, ``contact``, ``fh``): the same system typed twice, compared column by column.

    Errors are relative to each column's largest value; ``fs`` (default: ``rtol``) may
    get its own: through the exact ``ḟm`` it sees ``p̈`` and ``q̈2``, so it amplifies the
    first-order hold's state error of a curved ``fh`` by about ``kc4 kc2 / (kl m2)``."""
    fast = simulate_1dof(
        LoopSpec.from_options(
            PAPER.with_overrides(k),
            controller=controller,
            derivative=derivative,
            environment=env,
        ),
        op, duration_s=duration, output_dt_s=output_dt_s)
    ref = simulate_reference(k, contact, fh, fast.t_s, controller=controller,
                             tau_d_s=1e-3 if derivative == "filtered" else None,
                             corners=corners)
    for col in ("p_m", "q1_m", "q2_m", "fm_N", "fs_N", "fe_N"):
        scale = np.max(np.abs(ref[col]))
        tol = fs_rtol if (col == "fs_N" and fs_rtol is not None) else rtol
        np.testing.assert_allclose(getattr(fast, col), ref[col], rtol=0,
                                   atol=tol * max(scale, 1e-300), err_msg=col)
    return fast


def _ramp(t):
    return min(4.0 * t, 1.0)  # Ramp(slope=4.0, final=1.0)


def _paper_sine(t):
    return 2.0 * math.sin(math.pi * t)  # the paper's Sec. III fh = 2 sin(πt), N


@pytest.mark.parametrize(
    ("controller", "derivative"),
    [("proposed", "exact"), ("proposed", "filtered"), ("conventional", "exact"),
     ("feedforward", "exact")],
)
def test_fast_path_matches_solve_ivp_for_piecewise_linear_force(controller, derivative):
    # A ramp with its corner on the 1 ms grid: the first-order hold is exact, so the only
    # differences are the reference's tolerances.
    _compare_with_reference(PAPER_SEC_III, SPRING, Contact(500.0), Ramp(slope=4.0, final=1.0),
                            _ramp, controller, derivative, 0.6, 1e-6, corners=(0.25,))


def test_fast_path_matches_solve_ivp_for_the_papers_sinusoid():
    # FOH error bound h^2 max|f''| / 8 relative to the amplitude: (1e-3 pi)^2 / 8 = 1.2e-6
    # on the default 1 ms grid; 1.2e-8 on a 0.1 ms one, where fs can be compared too.
    _compare_with_reference(PAPER_SEC_III, SPRING, Contact(500.0), Sinusoid(2.0, 0.5),
                            _paper_sine, "proposed", "exact", 0.6, 5e-6, fs_rtol=2e-2)
    _compare_with_reference(PAPER_SEC_III, SPRING, Contact(500.0), Sinusoid(2.0, 0.5),
                            _paper_sine, "proposed", "exact", 0.6, 1e-6, output_dt_s=1e-4,
                            fs_rtol=1e-4)


def test_soft_gains_with_tip_damping_match_solve_ivp():
    k = {**PAPER_SEC_III, "kc1": 1000.0, "kc2": 20.0, "c2": 1.0}
    _compare_with_reference(k, KelvinVoigt(500.0, 5.0, unilateral=False), Contact(500.0, 5.0),
                            Ramp(slope=4.0, final=1.0), _ramp, "proposed", "exact", 1.0, 1e-6,
                            corners=(0.25,))


@pytest.mark.parametrize(("env", "contact"), [
    (UnilateralSpring(500.0, surface=2e-4), Contact(500.0, 0.0, 2e-4, unilateral=True)),
    (KelvinVoigt(500.0, 5.0, surface=2e-4), Contact(500.0, 5.0, 2e-4, unilateral=True))])
def test_unilateral_contact_matches_solve_ivp_with_events(env, contact):
    fast = _compare_with_reference(PAPER_SEC_III, env, contact, Sinusoid(2.0, 1.0),
                                   lambda t: 2.0 * math.sin(2.0 * math.pi * t), "proposed",
                                   "exact", 1.0, 2e-6, output_dt_s=1e-4, fs_rtol=1e-4)
    # touched and left (a Kelvin-Voigt tissue may let go before q2 crosses back: no event)
    assert fast.n_events >= 1 and fast.n_switch_intervals >= 2
    free = fast.q2_m < env.surface
    assert np.all(fast.fe_N[free] == 0.0)
    assert np.all(fast.fe_N <= 0.0)  # only pushes


def _step_path(params, env, op, rate, duration, controller="proposed", delay=0):
    """Per-tick loop: sensor -> controller.step() -> exact plant step (linear spring)."""
    ctrl = make_controller(controller, params, rate_hz=rate, delay_samples=delay)
    law = env.contact_law()
    phi, gu, g0, g1, g = digital_closed_loop(Plant1DOF(params), ctrl).plant_step(
        law.ke, law.be, law.surface)
    n = int(round(duration * rate))
    fh = op(np.arange(n + 1) / rate)
    x, xs = np.zeros(6), [np.zeros(6)]
    for k in range(n):
        u = np.array(ctrl.step(measure_positions(x)))
        x = phi @ x + gu @ u + g0 * fh[k] + g1 * fh[k + 1] + g
        xs.append(x)
    return np.array(xs)


@pytest.mark.parametrize(("controller", "delay"), [("proposed", 0), ("proposed", 2),
                                                   ("conventional", 1)])
def test_fast_digital_path_matches_per_tick_step_path(controller, delay):
    op = Sinusoid(2.0, 0.5)
    fast = simulate_1dof(
        LoopSpec.from_options(
            SOFT,
            controller=controller,
            rate_hz=2000.0,
            delay_s=delay / 2000.0,
            environment=SPRING,
        ),
        op, duration_s=0.5)
    xs = _step_path(SOFT, SPRING, op, 2000.0, 0.5, controller, delay)
    np.testing.assert_allclose(fast.p_m, xs[:, P], rtol=0, atol=1e-9 * np.abs(xs[:, P]).max())
    np.testing.assert_allclose(fast.q2_m, xs[:, Q2], rtol=0, atol=1e-9 * np.abs(xs[:, Q2]).max())


@pytest.mark.parametrize(("controller", "delay"), [("proposed", 0), ("proposed", 2),
                                                   ("conventional", 1), ("feedforward", 3)])
def test_fast_digital_path_matches_the_paper_only_digital_oracle(controller, delay):
    # the per-tick path above runs the controller's own step(); this one is the digital
    # law of docs/controllers-1dof.md typed again (tests/oracles/onedof_paper.py)
    fast = simulate_1dof(
        LoopSpec.from_options(SOFT, controller=controller, rate_hz=2000.0,
                              delay_s=delay / 2000.0, environment=SPRING),
        Sinusoid(2.0, 0.5), duration_s=0.5)
    k = {**PAPER_SEC_III, "kc1": 1000.0, "kc2": 20.0, "c2": 1.0}  # SOFT
    ref = simulate_digital_reference(k, 500.0, _paper_sine, 2000.0, 1000,
                                     controller=controller, delay_samples=delay)
    np.testing.assert_allclose(fast.t_s, ref["t_s"], rtol=0, atol=1e-12)
    # fs: through q̇d1 it differences qd1 = q2 − fm/kl, which amplifies round-off
    for col, tol in (("p_m", 1e-10), ("q1_m", 1e-10), ("q2_m", 1e-10), ("fm_N", 1e-10),
                     ("fs_N", 1e-8)):
        np.testing.assert_allclose(getattr(fast, col), ref[col], rtol=0,
                                   atol=tol * np.abs(ref[col]).max(), err_msg=col)


def _slope(x, y):
    return np.polyfit(np.log(x), np.log(y), 1)[0]


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_digital_converges_to_continuous_at_first_order(controller):
    op, dur = Sinusoid(2.0, 0.5), 1.0
    ref = simulate_1dof(
        LoopSpec.from_options(SOFT, controller=controller, environment=SPRING),
        op, duration_s=dur)
    rates = np.array([2000.0, 4000.0, 8000.0, 16000.0])
    errs = []
    for rate in rates:
        r = simulate_1dof(
            LoopSpec.from_options(SOFT, controller=controller, rate_hz=rate, environment=SPRING),
            op, duration_s=dur, output_dt_s=1e-3)
        errs.append(np.max(np.abs(r.p_m - ref.p_m)))
    order = _slope(1.0 / rates, np.array(errs))
    # ZOH on the forces and backward differences are both first order in T.
    assert 0.85 < order < 1.15, (errs, order)


def test_filtered_derivative_tends_to_exact():
    op, dur = Sinusoid(2.0, 0.5), 2.0
    exact = simulate_1dof(LoopSpec.from_options(PAPER, environment=SPRING), op, duration_s=dur)
    taus = np.array([4e-3, 2e-3, 1e-3, 5e-4])
    errs = [np.max(np.abs(simulate_1dof(
        LoopSpec.from_options(PAPER, derivative="filtered", tau_d_s=tau, environment=SPRING),
        op, duration_s=dur).p_m - exact.p_m)) for tau in taus]
    assert all(a > b for a, b in zip(errs, errs[1:], strict=False))
    assert 0.85 < _slope(taus, np.array(errs)) < 1.15  # s/(tau s + 1) = s - tau s^2 + ...


def test_papers_gains_diverge_at_1khz_with_the_time():
    with pytest.raises(SimulationDivergedError) as info:
        simulate_1dof(
            LoopSpec.from_options(PAPER, rate_hz=1000.0, environment=SPRING),
            Sinusoid(2.0, 0.5), duration_s=10.0)
    assert 0.0 < info.value.time_s < 1.0
    assert "diverged" in str(info.value)


def test_steady_state_is_unchanged_by_sampling_and_delay():
    want = analytic_steady_state(SOFT, 500.0, "proposed")
    r = simulate_1dof(
        LoopSpec.from_options(SOFT, rate_hz=2000.0, delay_s=2e-3, environment=SPRING),
        Constant(1.0), duration_s=40.0, output_dt_s=0.01)
    assert r.fh_N[-1] / r.p_m[-1] == pytest.approx(want.kt_N_per_m, rel=1e-6)
    assert r.fh_N[-1] / -r.fe_N[-1] == pytest.approx(want.force_ratio, rel=1e-6)


def test_unilateral_steady_state_in_contact():
    s = 1e-3
    env = UnilateralSpring(500.0, surface=s)
    r = simulate_1dof(
        LoopSpec.from_options(PAPER, environment=env),
        Constant(1.0), duration_s=30.0, output_dt_s=0.01)
    ratio = 1.0 + PAPER.slave.kl / PAPER.gains.kc3
    assert -r.fe_N[-1] == pytest.approx(1.0 / ratio, rel=1e-6)  # eq. (8)
    assert r.q2_m[-1] == pytest.approx(s + 1.0 / (ratio * 500.0), rel=1e-6)
    assert r.p_m[-1] == pytest.approx(r.q2_m[-1] + 1.0 / PAPER.gains.kc1, rel=1e-6)  # eq. (10)


def test_free_space_follows_the_operator():
    r = simulate_1dof(
        LoopSpec.from_options(PAPER, rate_hz=1e4, environment=FreeSpace1DOF()),
        Constant(0.5), duration_s=2.0)
    assert np.all(r.fe_N == 0.0)
    assert r.p_m[-1] > 0 and abs(r.p_m[-1] - r.q2_m[-1]) < 1e-3


def test_result_columns_and_files(tmp_path):
    calls = []
    r = simulate_1dof(
        LoopSpec.from_options(PAPER, environment=SPRING),
        Sinusoid(), duration_s=1.0, progress=calls.append)
    cols = r.to_columns()
    assert list(cols)[:2] == ["t_s", "p_m"]
    assert {"v_m_s", "q1_m", "q2_m", "fh_N", "fe_N", "fm_N", "fs_N"} <= set(cols)
    assert calls and calls[-1] == 1.0 and calls == sorted(calls)
    r.save_csv(tmp_path / "r.csv")
    r.save_npz(tmp_path / "r.npz")
    with np.load(tmp_path / "r.npz") as data:
        assert data["q2_m"].shape == r.q2_m.shape
    header = (tmp_path / "r.csv").read_text().splitlines()[0]
    assert header.startswith("t_s,p_m,v_m_s")


def test_output_grid_of_digital_run_is_decimated():
    r = simulate_1dof(
        LoopSpec.from_options(SOFT, rate_hz=1e4, environment=SPRING),
        Sinusoid(), duration_s=0.1, output_dt_s=1e-3)
    np.testing.assert_allclose(r.t_s, np.arange(101) * 1e-3, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [({"duration_s": 0.0}, ParameterError, "duration_s"),
     ({"duration_s": math.nan}, ParameterError, "duration_s"),
     ({"rate_hz": -5.0}, ParameterError, "rate_hz"),
     ({"rate_hz": 1e3, "delay_s": 1.5e-3}, ParameterError, "delay_s"),
     ({"delay_s": 1e-3}, ParameterError, "delay_s"),
     ({"rate_hz": 1e3, "output_dt_s": 1.5e-3}, ParameterError, "output_dt_s"),
     ({"controller": "magic"}, UnknownNameError, "unknown controller 'magic'"),
     ({"derivative": "guess"}, UnknownNameError, "unknown derivative 'guess'")],
)
def test_bad_settings_raise_named_errors(kwargs, exc, match):
    kw = {"duration_s": 1.0, **kwargs}
    run_kw = {k: kw.pop(k) for k in ("duration_s", "output_dt_s") if k in kw}
    with pytest.raises(exc, match=match):
        simulate_1dof(LoopSpec.from_options(SOFT, environment=SPRING, **kw), Sinusoid(),
                      **run_kw)


def test_bad_models_raise():
    with pytest.raises(ParameterError, match="environment"):
        simulate_1dof(
            LoopSpec.from_options(PAPER, environment=object()),
            Sinusoid(), duration_s=1.0)
    with pytest.raises(ParameterError, match="operator"):
        simulate_1dof(LoopSpec.from_options(PAPER, environment=SPRING), 3.0, duration_s=1.0)
    with pytest.raises(ParameterError, match="^kl:"):
        PAPER.with_overrides({"kl": math.inf})


def test_digital_unilateral_contact_matches_per_tick_solve_ivp():
    """Per tick: controller.step(), then the plant ODE with the raw nonlinear fe."""
    from scipy.integrate import solve_ivp

    env = KelvinVoigt(500.0, 5.0, surface=1e-4)
    rate, dur = 2000.0, 0.6
    op = Sinusoid(2.0, 1.0)
    fast = simulate_1dof(
        LoopSpec.from_options(SOFT, rate_hz=rate, environment=env),
        op, duration_s=dur)
    assert fast.n_switch_intervals >= 2
    ctrl = make_controller("proposed", SOFT, rate_hz=rate)
    plant = Plant1DOF(SOFT)
    x, xs, t = np.zeros(6), [np.zeros(6)], 1.0 / rate
    fh = op(np.arange(int(dur * rate) + 1) * t)
    for k in range(len(fh) - 1):
        u = ctrl.step(measure_positions(x))

        def rhs(tt, xx, u=u, k=k):
            f = fh[k] + (fh[k + 1] - fh[k]) * (tt - k * t) / t  # same FOH force model
            return plant.derivative(xx, np.array([u[0], u[1], f, env.force(xx[Q2], xx[DQ2])]))

        x = solve_ivp(rhs, (k * t, (k + 1) * t), x, method="LSODA", rtol=1e-11,
                      atol=1e-14).y[:, -1]
        xs.append(x)
    xs = np.array(xs)
    # the reference steps over the kink without locating it: allow 1e-5 of the scale
    np.testing.assert_allclose(fast.q2_m, xs[:, Q2], rtol=0, atol=1e-5 * np.abs(xs[:, Q2]).max())
