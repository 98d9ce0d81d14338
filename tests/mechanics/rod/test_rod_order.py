"""Convergence order of the fixed-step integrator over the number of nodes."""

import numpy as np
import pytest

from flexteleop.mechanics.rod import INTEGRATOR_ORDER, Rod, solve_rod


def _uhat(s):
    # smooth, non-constant precurvature with all three components (1/m)
    return np.array([8.0 * np.sin(60.0 * s), 15.0 + 5.0 * np.cos(40.0 * s), 3.0 * s / 0.05])


@pytest.mark.parametrize("load", ["tip_force", "moment_and_distributed"])
def test_observed_order_equals_declared_order(load):
    L = 0.05
    K = [3e-4, 4e-4, 2e-4]
    kwargs = (
        {"tip_force": [0.05, -0.04, 0.02]}
        if load == "tip_force"
        else {"tip_force": [0.0, 0.0, 0.0], "tip_moment": [2e-3, -1e-3, 5e-4],
              "distributed_force": [1.0, 0.5, 0.0]}
    )
    fine = solve_rod(Rod(L, K, _uhat, 1601), **kwargs)
    ns = np.array([21, 41, 81, 161])
    errs = []
    for n in ns:
        sol = solve_rod(Rod(L, K, _uhat, int(n)), **kwargs)
        errs.append(np.linalg.norm(sol.tip_position - fine.tip_position)
                    + L * np.linalg.norm(sol.tip_rotation - fine.tip_rotation))
    h = L / (ns - 1)
    slope = np.polyfit(np.log(h), np.log(errs), 1)[0]
    assert INTEGRATOR_ORDER == 4
    assert slope == pytest.approx(INTEGRATOR_ORDER, abs=0.25)


def test_node_sampled_precurvature_keeps_order_four():
    # û given as node samples (the shape-sensor path): cubic midpoint interpolation is O(h⁴)
    L = 0.05
    K = [3e-4, 3e-4, 3e-4]
    fine = solve_rod(Rod(L, K, _uhat, 1601), tip_force=[0.03, 0.02, -0.01])
    ns = np.array([21, 41, 81, 161])
    errs = []
    for n in ns:
        s = np.linspace(0, L, int(n))
        rod = Rod(L, K, np.array([_uhat(x) for x in s]), int(n))
        errs.append(np.linalg.norm(solve_rod(rod, [0.03, 0.02, -0.01]).tip_position
                                   - fine.tip_position))
    slope = np.polyfit(np.log(L / (ns - 1)), np.log(errs), 1)[0]
    assert slope == pytest.approx(4.0, abs=0.3)


def test_piecewise_precurvature_with_breaks_on_nodes_is_exact_arcs():
    # two constant-curvature sections, unloaded: each is an exact arc, joined tangentially
    rod = Rod.piecewise_constant([1.0, 1.0, 1.0], [0.02, 0.03], [[0.0, 10.0, 0.0],
                                                                [0.0, -20.0, 0.0]], n_nodes=51)
    sol = solve_rod(rod, np.zeros(3))
    k1, l1 = 10.0, 0.02
    p1 = np.array([(1 - np.cos(k1 * l1)) / k1, 0.0, np.sin(k1 * l1) / k1])
    j = 20  # node at s = 0.02
    assert np.allclose(sol.positions[j], p1, atol=1e-14)
    # second arc, curvature −20 about y in the rotated frame
    R1 = sol.rotations[j]
    k2, l2 = -20.0, 0.03
    local = np.array([(1 - np.cos(k2 * l2)) / k2, 0.0, np.sin(k2 * l2) / k2])
    assert np.allclose(sol.tip_position, p1 + R1 @ local, atol=1e-14)
