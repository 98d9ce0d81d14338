"""Exact solution vs the paper's one-pass approximation (reading note 9)."""

import numpy as np
import pytest

from flexteleop.mechanics.rod import Rod, compare_one_pass, solve_rod


def test_agree_exactly_at_zero_load():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [3.0, 12.0, 0.0], n_nodes=80)
    ex = solve_rod(rod, np.zeros(3))
    op = solve_rod(rod, np.zeros(3), method="one_pass")
    assert np.array_equal(ex.positions, op.positions)
    assert ex.iterations == 0 and op.residual == 0.0


def test_difference_grows_with_load_and_is_second_order_for_small_loads():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 15.0, 0.0], n_nodes=80)
    mags = np.array([1e-4, 2e-4, 4e-4, 8e-4, 0.01, 0.03, 0.1])
    c = compare_one_pass(rod, [0.0, 1.0, -1.0], mags)
    assert np.all(np.diff(c.tip_distance) > 0)
    # The one pass applies the load rotated by the (load-proportional) tip rotation, so
    # its error is O(|F|²): doubling the load quadruples the distance at small loads.
    ratios = c.tip_distance[1:4] / c.tip_distance[0:3]
    assert np.allclose(ratios, 4.0, rtol=0.02)
    # The residual it reports is the tip-frame angle it got wrong, O(|F|).
    assert np.allclose(c.one_pass_residual[1:4] / c.one_pass_residual[0:3], 2.0, rtol=0.02)
    assert np.all(c.relative_error[:4] < 0.01)


def test_one_pass_with_the_exact_tip_frame_is_exact():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 15.0, 0.0], n_nodes=80)
    F = [0.05, 0.02, -0.03]
    ex = solve_rod(rod, F)
    op = solve_rod(rod, F, method="one_pass", tip_rotation_guess=ex.tip_rotation)
    assert np.allclose(op.positions, ex.positions, atol=1e-12)
    assert op.residual == pytest.approx(0.0, abs=1e-11)
