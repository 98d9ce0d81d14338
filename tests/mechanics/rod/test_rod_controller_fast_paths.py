"""Fast paths used by the CTR controller: frame curvature and the unloaded tip position.

Each is checked against an independent, validated route (CurvatureEstimator.estimate,
solve_rod), not against its own output.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flexteleop.errors import SensorError
from flexteleop.mechanics.rod import CurvatureEstimator, Rod, RodSolver, solve_rod


def _helix_frames(n, length, kappa, tau, noise, seed):
    """Frenet-like frames of a helix of curvature kappa, torsion tau (1/m), with noise."""
    s = np.linspace(0.0, length, n)
    u = np.array([0.0, kappa, tau])
    rot = Rotation.from_rotvec(np.outer(s, u)).as_matrix()
    rng = np.random.default_rng(seed)
    return s, rot @ Rotation.from_rotvec(rng.normal(0.0, noise, (n, 3))).as_matrix()


@pytest.mark.parametrize("n_out", [21, 41])
@pytest.mark.parametrize("noise", [0.0, 1e-3])
def test_curvature_from_frames_equals_the_checked_estimate(n_out, noise):
    s, rot = _helix_frames(21, 0.05, 15.0, 4.0, noise, seed=3)
    est = CurvatureEstimator(s, n_out)
    fast = est.curvature_from_frames(rot).copy()
    ref = est.estimate(np.column_stack([0 * s, 0 * s, s]), rot).curvature  # frames path
    np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-12)
    if noise == 0.0:  # constant body curvature is recovered
        np.testing.assert_allclose(fast, np.tile([0.0, 15.0, 4.0], (n_out, 1)), atol=1e-9)


def test_curvature_from_frames_rejects_bad_frames():
    s, rot = _helix_frames(11, 0.05, 10.0, 0.0, 0.0, seed=0)
    est = CurvatureEstimator(s)
    bad = rot.copy()
    bad[4, 1, 2] = np.nan
    with pytest.raises(SensorError, match="NaN"):
        est.curvature_from_frames(bad)
    with pytest.raises(SensorError, match="shape"):
        est.curvature_from_frames(rot[:-1])


def _ctr_rod(n=41):
    return Rod.constant_curvature(0.045, [3e-4, 3e-4, 3e-4], [2.0, 7.5, 0.5], n_nodes=n)


def test_unloaded_tip_position_equals_the_exact_zero_load_solve():
    rod = _ctr_rod()
    rot0 = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    solver = RodSolver(rod, base_position=[1e-3, 0.0, -2e-3], base_rotation=rot0)
    ref = solve_rod(rod, np.zeros(3), base_position=[1e-3, 0.0, -2e-3],
                    base_rotation=rot0).tip_position
    np.testing.assert_allclose(solver.unloaded_tip_position(), ref, rtol=0, atol=1e-15)


def test_unloaded_tip_position_leaves_the_warm_start_alone():
    # Two warm-started solvers see the same loads; one also computes unloaded tips in
    # between (as the controller's bias correction does). Their loaded tips must match.
    rod = _ctr_rod()
    a, b = RodSolver(rod, warm_start=True), RodSolver(rod, warm_start=True)
    u = np.tile([2.0, 7.5, 0.5], (rod.n_nodes, 1))
    for k in range(6):
        f = np.array([0.01, -0.005, 0.03]) * (1.0 + 0.02 * k)
        uk = u * (1.0 + 1e-3 * k)
        a.set_precurvature(uk, 0.045)
        b.set_precurvature(uk, 0.045)
        ta = a.tip_position(f)
        b.unloaded_tip_position()
        tb = b.tip_position(f)
        b.unloaded_tip_position()
        np.testing.assert_array_equal(ta, tb)
