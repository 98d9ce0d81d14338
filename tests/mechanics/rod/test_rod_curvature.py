"""Curvature from a measured backbone: exact shapes, noise, sensor errors."""

import numpy as np
import pytest
from scipy.linalg import expm

from flexteleop.errors import SensorError
from flexteleop.mechanics.rod import CurvatureEstimator, Rod, estimate_curvature, solve_rod


def _arc(k, s):
    """Planar arc of curvature k bending towards +x from the base tangent +z."""
    return np.stack([(1 - np.cos(k * s)) / k, 0 * s, np.sin(k * s) / k], axis=1)


def _hat(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@pytest.mark.parametrize("given_s", [True, False])
def test_exact_arc_recovers_its_curvature(given_s):
    k, L = 20.0, 0.05
    s = np.linspace(0, L, 60)
    est = estimate_curvature(_arc(k, s), s=s if given_s else None)
    # u_y > 0 bends towards +x (docs/conventions.md); bias of a degree-4 local fit
    # over a window W is O((k W)⁴) relative: (20 · 0.005)⁴ = 1e-4
    assert np.allclose(est.curvature, [0.0, k, 0.0], atol=1e-3 * k)
    assert est.length == pytest.approx(L, rel=1e-4)


def test_arc_bending_towards_minus_y_has_positive_u_x():
    k = 15.0
    s = np.linspace(0, 0.06, 50)
    a = _arc(k, s)
    xyz = np.stack([0 * s, -a[:, 0], a[:, 2]], axis=1)
    est = estimate_curvature(xyz, s=s)
    assert np.allclose(est.curvature, [k, 0.0, 0.0], atol=1e-3 * k)


def test_helix_curvature_magnitude_and_shape_reconstruction():
    kap, tau = 20.0, 10.0
    c = np.hypot(kap, tau)
    a, b = kap / c**2, tau / c**2
    s = np.linspace(0, 0.1, 120)
    t = s * c
    xyz = np.stack([a * np.cos(t) - a, a * np.sin(t), b * t], axis=1)
    est = estimate_curvature(xyz, s=s, n_nodes=120)
    # rotation-minimising frame: |u| = κ, no twist
    assert np.allclose(np.linalg.norm(est.curvature, axis=1), kap, rtol=1e-3)
    assert np.all(est.curvature[:, 2] == 0.0)
    # the estimate, used as a precurvature, rebuilds the measured helix
    sol = solve_rod(est.to_rod([1.0, 1.0, 1.0]), np.zeros(3),
                    base_rotation=est.base_rotation, base_position=xyz[0])
    assert np.max(np.abs(sol.positions - xyz)) < 1e-4 * 0.1


def test_with_frames_recovers_full_curvature_including_twist():
    u = np.array([4.0, 12.0, 6.0])
    s = np.linspace(0, 0.05, 40)
    R = np.array([expm(x * _hat(u)) for x in s])
    rod = Rod.constant_curvature(0.05, [1, 1, 1], u, n_nodes=40)
    xyz = solve_rod(rod, np.zeros(3)).positions
    est = estimate_curvature(xyz, R, s=s)
    assert est.method == "frames"
    assert np.allclose(est.curvature, u, atol=1e-9)


def test_noise_error_is_bounded_and_shrinks_with_more_samples():
    k, L, sigma = 20.0, 0.05, 1e-5
    rng = np.random.default_rng(1234)
    rms = {}
    for N in (60, 480):
        s = np.linspace(0, L, N)
        est = CurvatureEstimator(s, n_nodes=50, smoothing=0.01)
        pred = est.curvature_noise_std(sigma)
        errs = []
        for _ in range(20):
            noisy = _arc(k, s) + rng.normal(0, sigma, (N, 3))
            errs.append(est.estimate(noisy).curvature[:, :2] - [0.0, k])
        errs = np.array(errs)
        rms[N] = np.sqrt(np.mean(errs**2))
        # bounded by the first-order noise prediction (plus the small noise-free bias)
        assert rms[N] <= 1.3 * np.sqrt(np.mean(pred**2)) + 1e-3 * k
    # 8× the samples in the same window: noise falls like 1/√8 ≈ 0.35
    assert rms[480] < 0.5 * rms[60]


@pytest.mark.parametrize(
    "positions, kwargs",
    [
        (np.zeros((3, 3)), {}),
        (np.full((20, 3), np.nan), {}),
        (np.zeros((20, 2)), {}),
        (_arc(10.0, np.linspace(0, 0.05, 20)), {"s": np.zeros(20)}),
        (_arc(10.0, np.linspace(0, 0.05, 20)), {"rotations": np.full((20, 3, 3), np.nan)}),
        (np.zeros((20, 3)), {}),
    ],
)
def test_bad_sensor_data_raises_sensor_error(positions, kwargs):
    with pytest.raises(SensorError):
        estimate_curvature(positions, **kwargs)


def test_fast_path_matches_full_estimate_and_rejects_nan():
    s = np.linspace(0, 0.05, 60)
    xyz = _arc(20.0, s)
    est = CurvatureEstimator(s, n_nodes=40)
    assert np.allclose(est.curvature(xyz), est.estimate(xyz).curvature, atol=1e-12)
    bad = xyz.copy()
    bad[17, 1] = np.nan
    with pytest.raises(SensorError):
        est.curvature(bad)
    with pytest.raises(SensorError):
        est.curvature(xyz[:-1])
