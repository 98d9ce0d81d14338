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
