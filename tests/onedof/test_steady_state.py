"""Steady state: closed forms vs linear algebra vs simulation, for several parameter sets."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from tests.oracles.onedof_paper import Contact, closed_loop_rhs

from flexteleop import ConvergenceError, ParameterError, SimulationDivergedError, TeleoperatorParams
from flexteleop.onedof import LinearSpring, LoopSpec
from flexteleop.onedof.analysis.steady_state import (
    analytic_steady_state,
    conventional_force_ratio,
    conventional_transmitted_stiffness,
    linear_steady_state,
    measured_stiffness,
    modal_settling_time,
    proposed_force_ratio,
    proposed_transmitted_stiffness,
)

PAPER = TeleoperatorParams.paper()


def _series(*k):
    return 1.0 / sum(1.0 / x for x in k)


def test_paper_closed_forms():
    # 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3)) and 1/kt = 1/kc1 + 1/kl + 1/ke (Sec. II-C)
    assert proposed_transmitted_stiffness(5000, 300, 200, 500) == pytest.approx(
        _series(5000, 500 * (1 + 200 / 300)), rel=1e-15)
    assert conventional_transmitted_stiffness(5000, 200, 500) == pytest.approx(
        _series(5000, 200, 500), rel=1e-15)
    assert proposed_force_ratio(300, 200) == pytest.approx(5 / 3)
    assert conventional_force_ratio(5000) == 1.0


def test_limits_of_the_closed_forms():
    # kc3 >> kl: full force transparency; kc1, kc3 >> ke, kl: kt -> ke (paper's remark)
    assert proposed_force_ratio(1e12, 200) == pytest.approx(1.0)
    assert proposed_transmitted_stiffness(1e12, 1e12, 200, 500) == pytest.approx(500, rel=1e-9)
    # conventional: never more than the link, even with infinite gain
    assert conventional_transmitted_stiffness(1e12, 200, 500) == pytest.approx(_series(200, 500))
    # general (unequal-gain) form reduces to the equal-gain one
    assert conventional_transmitted_stiffness(3000, 200, 500, 3000) == pytest.approx(
        conventional_transmitted_stiffness(3000, 200, 500))
    assert conventional_force_ratio(3000, 1500) == 2.0


gain = st.floats(0.1, 10.0)


@st.composite
def params_and_ke(draw):
    """Bounded, physically plausible parameter sets around the paper's."""
    ov = {
        "m": draw(st.floats(0.2, 2.0)), "c": draw(st.floats(1.0, 10.0)),
        "m1": draw(st.floats(0.5, 2.0)), "c1": draw(st.floats(1.0, 10.0)),
        "m2": draw(st.floats(0.05, 0.5)), "c2": draw(st.floats(0.5, 5.0)),
        "kl": draw(st.floats(100.0, 1000.0)), "kc1": draw(st.floats(500.0, 5000.0)),
        "kc2": draw(st.floats(10.0, 500.0)), "kc3": draw(st.floats(100.0, 1000.0)),
        "kc4": draw(st.floats(50.0, 500.0)),
    }
    return PAPER.with_overrides(ov), draw(st.floats(100.0, 2000.0))


@given(params_and_ke(), st.sampled_from(["proposed", "conventional"]))
def test_closed_form_equals_dc_solution_of_assembled_loop(pk, controller):
    params, ke = pk
    a = analytic_steady_state(params, ke, controller)
    b = linear_steady_state(params, ke, controller)
    for field in ("kt_N_per_m", "force_ratio", "p_m_per_N", "q1_m_per_N", "q2_m_per_N"):
        assert getattr(b, field) == pytest.approx(getattr(a, field), rel=1e-8)


@settings(max_examples=6)
@given(params_and_ke(), st.sampled_from(["proposed", "conventional"]))
def test_simulated_stiffness_matches_closed_form(pk, controller):
    params, ke = pk
    try:
        assume(modal_settling_time(params, ke, controller) < 60.0)
    except SimulationDivergedError:
        assume(False)
    want = analytic_steady_state(params, ke, controller)
    got = measured_stiffness(
        LoopSpec.from_options(params, controller=controller, environment=LinearSpring(ke))
    )
    assert got.kt_N_per_m == pytest.approx(want.kt_N_per_m, rel=1e-5)
    assert got.force_ratio == pytest.approx(want.force_ratio, rel=1e-5)


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_papers_values_simulated(controller):
    want = analytic_steady_state(PAPER, 500.0, controller)
    got = measured_stiffness(LoopSpec.from_options(PAPER, controller=controller), force_N=2.0)
    assert got.kt_N_per_m == pytest.approx(want.kt_N_per_m, rel=1e-6)
    assert got.force_ratio == pytest.approx(want.force_ratio, rel=1e-6)


def test_digital_and_filtered_steady_state_equal_the_continuous_one():
    soft = PAPER.with_overrides({"kc1": 1000.0, "kc2": 20.0, "c2": 1.0})
    want = analytic_steady_state(soft, 500.0, "proposed")
    dig = measured_stiffness(
        LoopSpec.from_options(soft, controller="proposed", rate_hz=2000.0, delay_s=1e-3)
    )
    filt = measured_stiffness(
        LoopSpec.from_options(soft, controller="proposed", derivative="filtered")
    )
    assert dig.kt_N_per_m == pytest.approx(want.kt_N_per_m, rel=1e-5)
    assert filt.kt_N_per_m == pytest.approx(want.kt_N_per_m, rel=1e-6)


def test_unstable_loop_raises_with_the_divergence_time():
    with pytest.raises(SimulationDivergedError) as info:
        measured_stiffness(LoopSpec.from_options(PAPER, controller="proposed", rate_hz=1000.0))
    assert info.value.time_s > 0.0


def test_bad_inputs():
    with pytest.raises(ParameterError, match="force_N"):
        measured_stiffness(LoopSpec.from_options(PAPER), force_N=0.0)
    with pytest.raises(ParameterError, match="^ke:"):
        analytic_steady_state(PAPER, -1.0, "proposed")
    with pytest.raises(ParameterError, match="^kc3:"):
        proposed_transmitted_stiffness(1.0, math.nan, 1.0, 1.0)
    with pytest.raises(ConvergenceError, match="max_duration_s"):
        measured_stiffness(
            LoopSpec.from_options(PAPER, controller="conventional"), max_duration_s=10.0
        )


def test_positions_per_newton_are_consistent():
    ss = analytic_steady_state(PAPER, 500.0, "proposed")
    # p = q2 + fh/kc1 (eq. 10) and fl = kl (q1 - q2) = -fe = 1/ratio
    assert ss.p_m_per_N == pytest.approx(ss.q2_m_per_N + 1 / PAPER.gains.kc1)
    assert PAPER.slave.kl * (ss.q1_m_per_N - ss.q2_m_per_N) == pytest.approx(1 / ss.force_ratio)
    assert np.isclose(500.0 * ss.q2_m_per_N, 1 / ss.force_ratio)


def _oracle_dc(k, ke, controller):
    """Rest state of the paper-only oracle under fh = 1 N: its RHS is affine in the state,
    so the rest state solves one linear system built from RHS evaluations."""
    rhs, _ = closed_loop_rhs(k, Contact(ke), lambda t: 1.0, controller, None)
    f0 = rhs(0.0, np.zeros(6), True)
    jac = np.column_stack([rhs(0.0, e, True) - f0 for e in np.eye(6)])
    y = np.linalg.solve(jac, -f0)
    return {"p": y[0], "q1": y[2], "q2": y[4]}  # the oracle's order: [p, ṗ, q1, q̇1, q2, q̇2]


@given(params_and_ke(), st.sampled_from(["proposed", "conventional"]))
def test_closed_forms_equal_the_rest_state_of_the_paper_only_oracle(pk, controller):
    params, ke = pk
    want = analytic_steady_state(params, ke, controller)
    got = _oracle_dc(params.as_dict(), ke, controller)
    assert got["p"] == pytest.approx(want.p_m_per_N, rel=1e-8)
    assert got["q1"] == pytest.approx(want.q1_m_per_N, rel=1e-8)
    assert got["q2"] == pytest.approx(want.q2_m_per_N, rel=1e-8)
    assert 1.0 / got["p"] == pytest.approx(want.kt_N_per_m, rel=1e-8)
    assert 1.0 / (ke * got["q2"]) == pytest.approx(want.force_ratio, rel=1e-8)  # fh / (−fe)


def test_simulated_rest_state_equals_the_paper_only_oracle():
    # the simulator's settled state under 1 N against the oracle's rest state (paper gains)
    for controller in ("proposed", "conventional"):
        got = measured_stiffness(LoopSpec.from_options(PAPER, controller=controller,
                                                       environment=LinearSpring(500.0)))
        want = _oracle_dc(PAPER.as_dict(), 500.0, controller)
        assert got.kt_N_per_m == pytest.approx(1.0 / want["p"], rel=1e-6)
        assert got.force_ratio == pytest.approx(1.0 / (500.0 * want["q2"]), rel=1e-6)
