"""The 1-DOF controllers: spec formulas, structure, registry, digital step vs matrices."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexteleop import ParameterError, TeleoperatorParams, UnknownNameError
from flexteleop.onedof.analysis.steady_state import linear_steady_state
from flexteleop.onedof.controllers import (
    CONTROLLERS,
    ContinuousController,
    ConventionalController,
    DigitalController,
    Measurement,
    ProposedController,
    get_controller_class,
    make_controller,
    register_controller,
)

PAPER = TeleoperatorParams.paper()
G = PAPER.gains
KL = PAPER.slave.kl
vals = st.floats(-1.0, 1.0)


@given(st.lists(vals, min_size=9, max_size=9))
def test_proposed_continuous_is_eqs_3_to_5(y):
    p, q1, q2, dp, dq1, dq2, ddp, ddq1, ddq2 = y
    fm, fs = ProposedController(G, kl=KL).output(np.zeros(0), Measurement(*y))
    fm_ref = -G.kc1 * (p - q2) - G.kc2 * (dp - dq2)  # eq. (3)
    dfm = -G.kc1 * (dp - dq2) - G.kc2 * (ddp - ddq2)
    qd1, dqd1 = q2 - fm_ref / KL, dq2 - dfm / KL  # eq. (4) re-derived
    fs_ref = -G.kc3 * (q1 - qd1) - G.kc4 * (dq1 - dqd1)  # eq. (5)
    assert fm == pytest.approx(fm_ref, rel=1e-12, abs=1e-9)
    assert fs == pytest.approx(fs_ref, rel=1e-12, abs=1e-9)


@given(st.lists(vals, min_size=9, max_size=9))
def test_conventional_is_symmetric_pd_on_joint(y):
    p, q1, _, dp, dq1, *_ = y
    fm, fs = ConventionalController(G, kl=KL).output(np.zeros(0), Measurement(*y))
    assert fm == pytest.approx(-G.kc1 * (p - q1) - G.kc2 * (dp - dq1), abs=1e-9)
    assert fs == pytest.approx(-fm, abs=1e-9)


@pytest.mark.parametrize("name", ["proposed", "conventional"])
@pytest.mark.parametrize("derivative", ["exact", "filtered"])
def test_continuous_linear_structure_reproduces_output(name, derivative):
    if name == "conventional" and derivative == "filtered":
        with pytest.raises(ParameterError, match="derivative"):  # no effect: refused
            make_controller(name, PAPER, derivative=derivative)
        return
    ctrl = make_controller(name, PAPER, derivative=derivative)
    lti = ctrl.linear_structure()
    rng = np.random.default_rng(1)
    for _ in range(5):
        xi, y = rng.normal(size=ctrl.n_states), rng.normal(size=9)
        meas = Measurement.from_vector(y)
        np.testing.assert_allclose(ctrl.output(xi, meas), lti.C @ xi + lti.D @ y, rtol=1e-12)
        np.testing.assert_allclose(ctrl.state_derivative(xi, meas), lti.A @ xi + lti.B @ y,
                                   rtol=1e-12)


@pytest.mark.parametrize("name", ["proposed", "conventional"])
@pytest.mark.parametrize("delay", [0, 1, 3])
def test_digital_step_agrees_with_its_state_space(name, delay):
    ctrl = make_controller(name, PAPER, rate_hz=2000.0, delay_samples=delay)
    lti = ctrl.linear_structure()
    ys = np.random.default_rng(2).normal(size=(30, 3))
    ctrl.reset()
    xi = lti.E @ ys[0]
    for y in ys:
        u = ctrl.step(Measurement(*y))
        # gains up to kc2/T = 1e7 N/m on O(1) inputs: compare relative to that scale
        np.testing.assert_allclose(u, lti.C @ xi + lti.D @ y, rtol=1e-9, atol=1e-9 * 1e7)
        xi = lti.A @ xi + lti.B @ y


def test_digital_proposed_follows_the_spec_tick_by_tick():
    """Direct transcription of docs/controllers-1dof.md with N = 2 (independent code)."""
    n, rate = 2, 1000.0
    t = 1.0 / rate
    ctrl = ProposedController(G, kl=KL, rate_hz=rate, delay_samples=n)
    ys = np.random.default_rng(3).normal(size=(20, 3))
    p, q1, q2 = ys.T

    def at(x, k):
        return x[max(k, 0)]

    def vel(x, k):
        return (at(x, k) - at(x, k - 1)) / t

    fm, qd1 = {}, {}
    for k in range(len(ys)):
        fm[k] = -G.kc1 * (p[k] - at(q2, k - n)) - G.kc2 * (vel(p, k) - vel(q2, k - n))
        qd1[k] = q2[k] - fm[max(k - n, 0)] / KL
        dqd1 = (qd1[k] - qd1[max(k - 1, 0)]) / t
        fs = -G.kc3 * (q1[k] - qd1[k]) - G.kc4 * (vel(q1, k) - dqd1)
        got = ctrl.step(Measurement(*ys[k]))
        np.testing.assert_allclose(got, (fm[k], fs), rtol=1e-10)


def test_digital_conventional_delay_shows_up_n_ticks_late():
    ctrl = ConventionalController(G, kl=KL, rate_hz=1000.0, delay_samples=3)
    fms = [ctrl.step(Measurement(0.0, 1e-3 if k == 2 else 0.0, 0.0))[0] for k in range(8)]
    # q1 impulse at k = 2 reaches the master at k = 5 (and its difference at k = 6)
    assert fms[:5] == [0.0] * 5
    assert fms[5] == pytest.approx(G.kc1 * 1e-3 + G.kc2 * 1e-3 * 1000.0)


def test_pushing_in_makes_the_slave_push_the_same_way():
    """Master pushed in (p > q2 = q1 = 0): the master resists, the slave pushes in."""
    meas = Measurement(1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    fm, fs = ProposedController(G, kl=KL).output(np.zeros(0), meas)
    assert fm < 0.0 < fs


class _PrintedSign(ProposedController):
    """Eq. (4) with the paper's printed sign, qd1 = q2 + fm/kl (for the test only)."""

    name = "printed-sign-eq4"

    def _ct_output(self, xi, meas):
        fm, _ = super()._ct_output(xi, meas)
        q1, q2, dq1, dq2 = meas.require("q1", "q2", "dq1", "dq2")
        qd1 = q2 + fm / self.kl
        dqd1 = dq2 + self._fm_dot(xi, meas) / self.kl
        return fm, -self.gains.kc3 * (q1 - qd1) - self.gains.kc4 * (dq1 - dqd1)


def test_printed_sign_of_eq4_pushes_against_the_operator():
    meas = Measurement(1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    _, fs = _PrintedSign(G, kl=KL).output(np.zeros(0), meas)
    assert fs < 0.0  # pulls the tip back while the operator pushes in
    register_controller(_PrintedSign)
    try:
        ss = linear_steady_state(PAPER, 500.0, "printed-sign-eq4")
    finally:
        CONTROLLERS.remove("printed-sign-eq4")
    # Steady state: fh = +(1 + kl/kc3) fe, i.e. fe > 0 while the operator pushes in:
    # the tip is pulled out of the tissue (q2 < 0), against the operator.
    assert ss.force_ratio == pytest.approx(-(1.0 + KL / G.kc3), rel=1e-9)
    assert ss.q2_m_per_N < 0.0


def test_a_variant_controller_is_one_class():
    @register_controller
    class ScaleFree(ProposedController):
        name = "test-scale-free"

    try:
        assert get_controller_class("test-scale-free") is ScaleFree
        c = make_controller("test-scale-free", PAPER, rate_hz=1e4)
        assert isinstance(c, DigitalController)
    finally:
        CONTROLLERS.remove("test-scale-free")


def test_redefining_a_controller_replaces_it_but_a_name_clash_is_refused():
    def define():
        @register_controller
        class Variant(ProposedController):
            name = "test-variant"

        return Variant

    try:
        first, second = define(), define()  # e.g. a notebook cell run twice
        assert first is not second and get_controller_class("test-variant") is second
        with pytest.raises(ParameterError, match="'proposed' is taken"):

            @register_controller
            class Clash(ProposedController):
                name = "proposed"
    finally:
        CONTROLLERS.remove("test-variant")
    assert get_controller_class("proposed") is ProposedController


def test_registry_and_protocols():
    assert set(CONTROLLERS) >= {"proposed", "conventional"}
    with pytest.raises(UnknownNameError, match="unknown controller 'pid'"):
        get_controller_class("pid")
    assert isinstance(make_controller("proposed", PAPER), ContinuousController)
    assert isinstance(make_controller("conventional", PAPER, rate_hz=1e3), DigitalController)


def test_controller_cannot_see_forces_and_is_built_from_gains_only():
    names = {f.name for f in dataclasses.fields(Measurement)}
    assert not names & {"fh", "fe", "fl"}
    ProposedController(G, kl=KL)  # no plant object needed


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [({"delay_samples": 2}, ParameterError, "delay_s"),
     ({"rate_hz": -1.0}, ParameterError, "rate_hz"),
     ({"rate_hz": 1e3, "delay_samples": 1.5}, ParameterError, "delay_samples"),
     ({"derivative": "euler"}, UnknownNameError, "unknown derivative 'euler'"),
     ({"tau_d_s": 0.0}, ParameterError, "tau_d_s")],
)
def test_bad_controller_settings(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ProposedController(G, kl=KL, **kwargs)


def test_missing_measurement_is_reported():
    with pytest.raises(ParameterError, match="^ddp:"):
        ProposedController(G, kl=KL).output(np.zeros(0), Measurement(0, 0, 0, 0, 0, 0))
    with pytest.raises(ParameterError, match="digital"):
        ProposedController(G, kl=KL).step(Measurement(0, 0, 0))
