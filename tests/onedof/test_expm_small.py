"""expm_small (the simulator's matrix exponential) against analytic cases and scipy."""

import numpy as np
import pytest
import scipy.linalg

from flexteleop.onedof._expm import expm_small


def test_rotation_generator_gives_the_rotation():
    for theta in (1e-3, 0.3, 2.0, 40.0):  # every Padé degree and scaling
        a = np.array([[0.0, -theta], [theta, 0.0]])
        want = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        assert np.allclose(expm_small(a), want, rtol=0, atol=1e-13 * max(1.0, theta))


def test_nilpotent_and_diagonal():
    n = np.diag(np.ones(3), 1)  # exp = I + N + N²/2 + N³/6
    want = np.eye(4) + n + n @ n / 2 + n @ n @ n / 6
    assert np.allclose(expm_small(n), want, rtol=1e-15, atol=1e-15)
    d = np.diag([-50.0, -1.0, 0.0, 3.0])
    assert np.allclose(expm_small(d), np.diag(np.exp(np.diag(d))), rtol=1e-13, atol=0)


@pytest.mark.parametrize("scale", [1e-5, 1e-2, 0.2, 1.0, 4.0, 30.0])
def test_matches_scipy_on_random_matrices(scale):
    rng = np.random.default_rng(7)
    for _ in range(10):
        a = rng.standard_normal((13, 13)) * scale / np.sqrt(13)
        want = scipy.linalg.expm(a)
        err = np.max(np.abs(expm_small(a) - want)) / np.max(np.abs(want))
        assert err < 1e-12


@pytest.mark.parametrize("coupling", [1e3, 1e6, 1e9])
def test_badly_scaled_matrix_is_exact_to_rounding(coupling):
    """exp([[a, c], [0, d]]) = [[e^a, c (e^a − e^d)/(a − d)], [0, e^d]]: a large coupling
    c makes the 1-norm large with small eigenvalues (the simulator's FOH matrices are so);
    balancing keeps every entry at rounding level (unbalanced: ~1e-8 at c = 1e6)."""
    a_, d_ = -1.0, -2.5
    m = np.array([[a_, coupling], [0.0, d_]])
    want = np.array([[np.exp(a_), coupling * (np.exp(a_) - np.exp(d_)) / (a_ - d_)],
                     [0.0, np.exp(d_)]])
    got = expm_small(m)
    assert np.all(np.abs(got - want) <= 1e-14 * np.abs(want) + 1e-300)


def test_simulator_discretisation_matches_scipy():
    """The 1-DOF closed loop's FOH matrix (feed-forward controller, ke = 500 N/m, 1 ms):
    against scipy's expm (Al-Mohy & Higham 2009, another algorithm) to 1e-13."""
    import flexteleop.onedof.closed_loop as cl
    from flexteleop.onedof import Constant, LinearSpring, LoopSpec, TeleoperatorParams
    from flexteleop.onedof.simulate import _build_setup, _check_inputs

    seen = []
    spec = LoopSpec.from_options(TeleoperatorParams.paper(), controller="feedforward",
                                 environment=LinearSpring(500.0))
    law = _check_inputs(spec.params, spec.environment, Constant(1.0))
    orig = cl._expm
    cl._expm = lambda x: (seen.append(np.array(x)), orig(x))[1]
    try:
        _build_setup(spec, law, 1e-3)
    finally:
        cl._expm = orig
    m = seen[-1]
    assert np.linalg.norm(m, 1) > 1e4 > 1e3 * np.max(np.abs(np.linalg.eigvals(m)))
    want = scipy.linalg.expm(m)
    assert np.max(np.abs(expm_small(m) - want)) <= 1e-13 * np.max(np.abs(want))
