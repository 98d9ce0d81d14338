"""Transparency: DC limit against the closed-form steady state; two-port termination."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.crosscheck import steady_sine_response
from flexteleop.onedof.analysis.transparency import (
    transmitted_impedance,
    transmitted_stiffness_dc,
    transparency,
)
from flexteleop.onedof.analysis.twoport import terminated_stiffness, twoport_response

P = TeleoperatorParams.paper()


def kt_closed_form(name, g, kl, ke):
    # docs/conventions.md and docs/analysis-1dof.md, written out independently here
    if name == "proposed":
        return 1 / (1 / g["kc1"] + 1 / (ke * (1 + kl / g["kc3"])))
    if name == "conventional":
        return 1 / (1 / g["kc1"] + 1 / kl + 1 / ke)
    return 1 / (1 / g["kc1"] + 1 / ke)


pos = st.floats(min_value=10.0, max_value=1e5)


@settings(max_examples=30)
@given(kc1=pos, kc2=st.floats(0.0, 1e4), kc3=pos, kc4=st.floats(0.0, 1e4),
       kl=st.floats(10.0, 1e4), ke=st.floats(1.0, 1e5), m=st.floats(0.05, 5.0),
       c=st.floats(0.0, 20.0))
def test_low_frequency_zt_equals_steady_state_kt(kc1, kc2, kc3, kc4, kl, ke, m, c):
    g = dict(kc1=kc1, kc2=kc2, kc3=kc3, kc4=kc4)
    p = P.with_overrides({**g, "kl": kl, "m": m, "c": c})
    for name in ("proposed", "conventional", "feedforward"):
        want = kt_closed_form(name, g, kl, ke)
        np.testing.assert_allclose(transmitted_stiffness_dc(p, ke, controller=name), want,
                                   rtol=1e-7)
        # |Zt(jω)| -> kt as ω -> 0 (continuous and digital)
        z = transmitted_impedance(LoopSpec.from_options(p, controller=name), [1e-6], ke=ke)[0]
        np.testing.assert_allclose(abs(z), want, rtol=1e-4)


def test_digital_low_frequency_zt_equals_kt():
    for name in ("proposed", "conventional", "feedforward"):
        z = transmitted_impedance(
            LoopSpec.from_options(P, controller=name, rate_hz=20000.0), [1e-5], ke=500.0
        )[0]
        np.testing.assert_allclose(abs(z), kt_closed_form(name, P.gains.__dict__, 200.0,
                                                          500.0), rtol=1e-4)


@pytest.mark.parametrize("controller", ["proposed", "conventional", "feedforward"])
def test_twoport_terminated_by_spring_equals_closed_loop(controller):
    w = np.logspace(-1, 3, 30)
    Y = twoport_response(LoopSpec.from_options(P, controller=controller), w).Y
    z2 = terminated_stiffness(Y, w, 800.0 + 1j * w * 3.0)
    z1 = transmitted_impedance(LoopSpec.from_options(P, controller=controller), w, ke=800.0, be=3.0)
    np.testing.assert_allclose(z2, z1, rtol=1e-7)


@pytest.mark.parametrize("controller", ["proposed", "feedforward", "conventional"])
def test_frequency_response_agrees_with_time_simulation(controller):
    # steady sinusoid fh = sin(ωt): amplitude and phase of p from the simulator
    for w in (0.7, 4.0, 25.0):
        fit = steady_sine_response(
            LoopSpec.from_options(P, controller=controller), w, ke=500.0, settle_s=12.0, n_periods=3
        )
        zt = transmitted_impedance(LoopSpec.from_options(P, controller=controller), [w], ke=500.0)[
            0
        ]
        np.testing.assert_allclose(abs(fit.zt_N_per_m), abs(zt), rtol=2e-3)
        assert abs(np.angle(fit.zt_N_per_m / zt)) < 2e-3


def test_bandwidth_is_where_ratio_leaves_the_band():
    r = transparency(LoopSpec.from_options(P, controller="feedforward"), tolerance_db=3.0)
    assert r.bandwidth_within_grid
    z = transmitted_impedance(
        LoopSpec.from_options(P, controller="feedforward"), [r.bandwidth_rad_s], ke=500.0
    )[0]
    np.testing.assert_allclose(abs(20 * np.log10(abs(z / 500.0) / r.ratio_dc)), 3.0, atol=1e-6)
    below = r.omega_rad_s < r.bandwidth_rad_s
    assert np.all(np.abs(r.ratio_db[below] - 20 * np.log10(r.ratio_dc)) <= 3.0 + 1e-9)


def test_transparency_bad_inputs():
    with pytest.raises(ParameterError, match="ke"):
        transparency(LoopSpec.from_options(P), ke=0.0)
    with pytest.raises(ParameterError, match="omega"):
        transparency(LoopSpec.from_options(P), omega=[10.0, 1.0])
    with pytest.raises(ParameterError, match="Nyquist"):
        transparency(LoopSpec.from_options(P, rate_hz=100.0), omega=[1.0, 1000.0])
    with pytest.raises(UnknownNameError):
        transparency(LoopSpec.from_options(P, controller="bogus"))
    with pytest.raises(ParameterError, match="tolerance_db"):
        transparency(LoopSpec.from_options(P), tolerance_db=-1.0)


@pytest.mark.parametrize("controller,delay_s", [("proposed", 0.0), ("feedforward", 5e-4),
                                                ("conventional", 5e-4)])
def test_digital_frequency_response_agrees_with_digital_simulation(controller, delay_s):
    # sampled-data approximation (ZOH, aliasing neglected) vs the simulator's digital loop
    rate = 20000.0
    for w in (1.5, 12.0):
        fit = steady_sine_response(
            LoopSpec.from_options(P, controller=controller, rate_hz=rate, delay_s=delay_s),
            w,
            ke=500.0,
            settle_s=12.0,
            n_periods=2,
        )
        zt = transmitted_impedance(
            LoopSpec.from_options(P, controller=controller, rate_hz=rate, delay_s=delay_s),
            [w],
            ke=500.0,
        )[0]
        np.testing.assert_allclose(abs(fit.zt_N_per_m), abs(zt), rtol=2e-3)
        assert abs(np.angle(fit.zt_N_per_m / zt)) < 3e-3
