"""Llewellyn's criterion: textbook passive/active two-ports, invariance, the teleoperator."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.errors import ParameterError
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.passivity import (
    absolute_stability,
    frequency_grid,
    llewellyn,
    llewellyn_margins,
    violation_bands,
)
from flexteleop.onedof.analysis.stability import stable_batch
from flexteleop.onedof.analysis.twoport import hybrid_from_admittance, twoport_response

P = TeleoperatorParams.paper()
W = np.logspace(-2, 4, 400)


def t_network(Z1, Z2, Z3):
    """Impedance matrix of a T network: series Z1, Z2, shunt Z3 (textbook)."""
    z = np.empty((*np.shape(Z1), 2, 2), dtype=complex)
    z[..., 0, 0], z[..., 1, 1] = Z1 + Z3, Z2 + Z3
    z[..., 0, 1] = z[..., 1, 0] = Z3
    return z


def test_passive_rlc_t_network_is_absolutely_stable():
    s = 1j * W
    z = t_network(2.0 + 0.01 * s, 1.0 + 1.0 / (0.05 * s), 0.5 + 0.2 * s + 1.0 / (0.1 * s))
    assert np.all(llewellyn_margins(z) >= 0.0)
    _, _, eta = llewellyn(z)
    assert np.all(eta >= 1.0 - 1e-9)


def test_mass_spring_damper_two_port_admittance_passes():
    # two masses on dampers to ground, coupled by a spring-damper: Y = (Z)^-1 with
    # Z = [[m1 s + b1 + Zc, -Zc], [-Zc, m2 s + b2 + Zc]] (velocity form), Zc = k/s + b
    s = 1j * W
    Zc = 300.0 / s + 2.0
    Z = np.empty((W.size, 2, 2), dtype=complex)
    Z[:, 0, 0], Z[:, 1, 1] = 0.5 * s + 1.0 + Zc, 0.1 * s + 0.3 + Zc
    Z[:, 0, 1] = Z[:, 1, 0] = -Zc
    bands, _, _ = violation_bands(lambda w: llewellyn_margins(
        np.linalg.inv(_msd(w))), W)
    assert bands == []
    assert np.all(llewellyn_margins(np.linalg.inv(Z)) >= 0.0)


def _msd(w):
    s = 1j * w
    Zc = 300.0 / s + 2.0
    Z = np.empty((w.size, 2, 2), dtype=complex)
    Z[:, 0, 0], Z[:, 1, 1] = 0.5 * s + 1.0 + Zc, 0.1 * s + 0.3 + Zc
    Z[:, 0, 1] = Z[:, 1, 0] = -Zc
    return Z


def test_negative_resistance_fails():
    s = 1j * W
    z = t_network(-0.5 + 0.01 * s, 1.0 + 0.02 * s, 0.3 + 1.0 / (0.1 * s))
    assert np.any(llewellyn_margins(z)[0] < 0.0)  # Re z11 < 0
    # resistive T with negative series arms: Re z11 > 0 but η = (2·1·1 − 4)/4 < 1
    _, _, eta = llewellyn(t_network(np.full(3, -1.0), np.full(3, -1.0), np.full(3, 2.0)))
    np.testing.assert_allclose(eta, -0.5)
    assert np.all(llewellyn_margins(t_network(np.full(3, -1.0), np.full(3, -1.0),
                                              np.full(3, 2.0)))[2] < 0.0)


cplx = st.complex_numbers(min_magnitude=0.1, max_magnitude=10.0, allow_nan=False,
                          allow_infinity=False)


@settings(max_examples=60)
@given(cplx, cplx, cplx, cplx)
def test_eta_invariant_across_immittance_representations(a, b, c, d):
    Y = np.array([[a, b], [c, d]])
    if abs(np.linalg.det(Y)) < 1e-3 or abs(a) < 1e-3:
        return
    eta_y = llewellyn(Y)[2]
    eta_z = llewellyn(np.linalg.inv(Y))[2]
    eta_h = llewellyn(hybrid_from_admittance(Y))[2]
    np.testing.assert_allclose([eta_z, eta_h], [eta_y, eta_y], rtol=1e-6, atol=1e-8)
    # and the whole criterion agrees (the three conditions together)
    ok = [bool(np.all(llewellyn_margins(M) >= 0)) for M in
          (Y, np.linalg.inv(Y), hybrid_from_admittance(Y))]
    if abs(eta_y - 1) > 1e-6:
        assert ok[0] == ok[1] == ok[2]


def test_violation_bands_finds_a_narrow_dip_between_grid_points():
    w0 = 37.3

    def margin(w):
        g = 1.0 - 1.5 * np.exp(-((np.log(w / w0)) / 0.003) ** 2)
        return np.stack([g, np.ones_like(w), np.ones_like(w)])

    grid = frequency_grid(1.0, 1e3, 60)  # spacing in log ≫ width of the dip
    assert np.all(margin(grid) > 0.0)
    bands, _, _ = violation_bands(margin, grid)
    assert len(bands) == 1
    lo, hi = bands[0]
    half = 0.003 * np.sqrt(np.log(1.5))  # analytic edges: g = 0
    np.testing.assert_allclose([lo, hi], [w0 * np.exp(-half), w0 * np.exp(half)], rtol=1e-6)


def test_conventional_absolutely_stable_as_a_passive_network():
    # PD coupling + masses + dampers + link spring is a passive mechanical network
    r = absolute_stability(LoopSpec.from_options(P, controller="conventional"))
    assert r.absolutely_stable and r.violations == []


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_verdict_consistent_with_passive_terminations(controller):
    """Not absolutely stable <=> some passive termination destabilises (searched here).

    Operator: extra mass and damping on the master; environment: spring-damper. All
    passive. The conventional loop must survive every one; the proposed, which fails
    Llewellyn's criterion, must be destabilised by some.
    """
    r = absolute_stability(LoopSpec.from_options(P, controller=controller), n_omega=300)
    rng = np.random.default_rng(0)
    n = 3000
    mh, ch = 10 ** rng.uniform(-1, 2, n), 10 ** rng.uniform(-3, 3, n)
    ke, be = 10 ** rng.uniform(0, 7, n), 10 ** rng.uniform(-3, 3, n)
    st_, _ = stable_batch(
        LoopSpec.from_options(P, controller=controller),
        ke=ke,
        be=be,
        overrides={"m": P.master.m + mh, "c": P.master.c + ch},
    )
    assert r.absolutely_stable == bool(np.all(st_))


def test_twoport_sign_convention_power():
    # at DC a free teleoperator moves as one damped body: Y(0) ~ [[1, 1], [1, 1]]/(c+c1+c2)
    Y = twoport_response(LoopSpec.from_options(P, controller="conventional"), [1e-6]).Y[0]
    np.testing.assert_allclose(Y.real, np.full((2, 2), 1 / 6.0), rtol=1e-5)


def test_bad_frequency_range():
    with pytest.raises(ParameterError, match="omega_max"):
        absolute_stability(LoopSpec.from_options(P), omega_min=10.0, omega_max=1.0)
    with pytest.raises(ParameterError, match="omega_min"):
        absolute_stability(LoopSpec.from_options(P), omega_min=-1.0)
    with pytest.raises(ParameterError, match="Nyquist"):
        absolute_stability(LoopSpec.from_options(P, rate_hz=100.0), omega_max=1000.0)
    with pytest.raises(ParameterError, match="n_omega"):
        absolute_stability(LoopSpec.from_options(P), n_omega=3)
