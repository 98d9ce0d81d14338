"""Linear 1-DOF models: state space vs operator form vs the digital spec, written apart."""

import numpy as np
import pytest
import scipy.signal

from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.linear import (
    continuous_model,
    controller_fir,
    delay_samples,
    digital_model,
    dynamic_stiffness,
    inv3_entries,
    translation_deflated,
    zoh_discretize,
)

P = TeleoperatorParams.paper()
BUILTIN_CONTROLLERS = ["proposed", "conventional", "feedforward"]
W = np.array([0.3, 2.0, 17.0, 150.0, 900.0])


@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
@pytest.mark.parametrize("derivative", ["exact", "filtered"])
def test_state_space_matches_dynamic_stiffness(controller, derivative):
    # Two implementations: python-control's frequency response of the hand-built state
    # space, and the 3x3 dynamic stiffness from the operator form.
    if controller == "conventional" and derivative == "filtered":
        with pytest.raises(ParameterError, match="derivative"):  # no effect: refused
            continuous_model(LoopSpec.from_options(P, controller=controller, derivative=derivative))
        return
    m = continuous_model(
        LoopSpec.from_options(P, controller=controller, derivative=derivative), ke=500.0, be=2.0
    )
    H = np.squeeze(m.to_control().frequency_response(W).complex)  # (8, n)
    dyn = dynamic_stiffness(
        LoopSpec.from_options(P, controller=controller, derivative=derivative), W, ke=500.0, be=2.0
    )
    G = np.linalg.inv(dyn)[:, :, 0]  # x / fh
    np.testing.assert_allclose(H[0], G[:, 0], rtol=1e-8)
    np.testing.assert_allclose(H[2], G[:, 2], rtol=1e-8)
    np.testing.assert_allclose(H[3], 1j * W * G[:, 0], rtol=1e-8)


def test_open_port_model_has_two_inputs_and_translation_mode():
    m = continuous_model(LoopSpec.from_options(P))
    assert m.B.shape == (6, 2)
    ev = np.sort_complex(m.poles())
    red = np.sort_complex(np.linalg.eigvals(translation_deflated(m.A, False)))
    # removing the exact zero eigenvalue leaves the others unchanged
    k = np.argmin(np.abs(ev))
    assert abs(ev[k]) < 1e-6
    np.testing.assert_allclose(np.sort_complex(np.delete(ev, k)), red, rtol=1e-7, atol=1e-8)


def test_filtered_derivative_tends_to_exact():
    e = dynamic_stiffness(LoopSpec.from_options(P, derivative="exact"), W)
    f = dynamic_stiffness(LoopSpec.from_options(P, derivative="filtered", tau_d_s=1e-7), W)
    np.testing.assert_allclose(f, e, rtol=1e-4, atol=1e-6)


def test_zoh_matches_scipy():
    m = continuous_model(LoopSpec.from_options(P), ke=300.0)
    T = 1e-3
    Ad, Bd = zoh_discretize(m.A, m.B, T)
    ref = scipy.signal.cont2discrete((m.A, m.B, m.C, m.D), T, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Bd, ref[1], rtol=1e-10, atol=1e-14)


def _spec_controller(name, ys, T, N, g, kl):
    """The digital controller exactly as docs/controllers-1dof.md writes it, per tick."""
    out = []
    hist = lambda a, k: a[max(k, 0)]  # noqa: E731  negative indices take the k = 0 value
    p, q1, q2 = ys[:, 0], ys[:, 1], ys[:, 2]
    vel = lambda a, k: (hist(a, k) - hist(a, k - 1)) / T  # noqa: E731
    fm_list = []
    qd1_list = []
    for k in range(len(ys)):
        if name == "conventional":
            fm = -g.kc1 * (p[k] - hist(q1, k - N)) - g.kc2 * (vel(p, k) - vel(q1, k - N))
            fs = -g.kc1 * (q1[k] - hist(p, k - N)) - g.kc2 * (vel(q1, k) - vel(p, k - N))
        else:
            fm = -g.kc1 * (p[k] - hist(q2, k - N)) - g.kc2 * (vel(p, k) - vel(q2, k - N))
            fm_list.append(fm)
            fm_del = fm_list[max(k - N, 0)]
            qd1 = q2[k] - fm_del / kl
            qd1_list.append(qd1)
            dqd1 = (qd1 - qd1_list[max(k - 1, 0)]) / T
            fs = -g.kc3 * (q1[k] - qd1) - g.kc4 * (vel(q1, k) - dqd1)
            if name == "feedforward":
                fs -= fm_del
        out.append((fm, fs))
    return np.array(out)


@pytest.mark.parametrize("controller", BUILTIN_CONTROLLERS)
@pytest.mark.parametrize("n_delay", [0, 2])
def test_fir_matches_spec_transcription(controller, n_delay):
    rate = 2000.0
    G = controller_fir(
        LoopSpec.from_options(P, controller=controller, rate_hz=rate, delay_s=n_delay / rate)
    )
    rng = np.random.default_rng(1)
    ys = np.zeros((40, 3))
    ys[10:] = rng.normal(scale=1e-3, size=(30, 3))  # starts at rest: history rule irrelevant
    ref = _spec_controller(controller, ys, 1 / rate, n_delay, P.gains, P.slave.kl)
    L = G.shape[0] - 1
    got = np.array([sum(G[j] @ ys[k - j] for j in range(L + 1) if k - j >= 0)
                    for k in range(len(ys))])
    np.testing.assert_allclose(got[20:], ref[20:], rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_digital_dc_gain_equals_continuous():
    # x_ss = (I − A)^{-1} B fh: the tip spring's steady state is rate independent
    dm = digital_model(LoopSpec.from_options(P, rate_hz=20000.0), ke=500.0)
    xss = np.linalg.solve(np.eye(dm.A.shape[0]) - dm.A, dm.B[:, 0])
    kt = 1.0 / xss[0]
    # (I − A) is ill-conditioned (poles near z = 1): agreement to ~1e-6
    np.testing.assert_allclose(kt, 1 / (1 / 5000 + 1 / (500 * (1 + 200 / 300))), rtol=1e-5)


def test_bad_inputs():
    with pytest.raises(UnknownNameError, match="controller"):
        continuous_model(LoopSpec.from_options(P, controller="nope"))
    with pytest.raises(UnknownNameError, match="derivative"):
        continuous_model(LoopSpec.from_options(P, derivative="magic"))
    with pytest.raises(ParameterError, match="delay_s"):
        delay_samples(0.0015, 1000.0)
    with pytest.raises(ParameterError, match="omega"):
        dynamic_stiffness(LoopSpec.from_options(P), [-1.0, 2.0])
    with pytest.raises(ParameterError, match="ke"):
        continuous_model(LoopSpec.from_options(P), ke=-5.0)
    with pytest.raises(ParameterError, match="kc1"):
        dynamic_stiffness(LoopSpec.from_options(P), W, overrides={"kc1": np.array([1.0, -2.0])})
    with pytest.raises(UnknownNameError):
        dynamic_stiffness(LoopSpec.from_options(P), W, overrides={"kzz": 1.0})


def test_inverse_entries_match_numpy():
    rng = np.random.default_rng(3)
    D = rng.normal(size=(20, 3, 3)) + 1j * rng.normal(size=(20, 3, 3))
    inv = np.linalg.inv(D)
    np.testing.assert_allclose(inv3_entries(D), inv[:, [0, 2]][:, :, [0, 2]], rtol=1e-10)
