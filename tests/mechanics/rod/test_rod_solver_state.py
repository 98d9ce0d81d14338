"""RodSolver's compiled state: the unloaded tip frame follows set_precurvature.

Checked against solve_rod on a freshly built Rod (independent of the solver's state).
"""

import numpy as np
import pytest

from flexteleop.mechanics.rod import Rod, RodSolver, solve_rod


@pytest.mark.parametrize("warm_start", [False, True])
def test_new_precurvature_and_length_are_used_by_both_methods(warm_start):
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 2e-4], [0.0, 10.0, 0.0], n_nodes=41)
    solver = RodSolver(rod, warm_start=warm_start)
    F = np.array([0.01, -0.02, 0.005])
    solver.solve(F)  # state from the old rod (tip frames, Jacobian)
    u_new = np.tile([3.0, 6.0, 1.0], (41, 1))
    solver.set_precurvature(u_new, length=0.04)
    new_rod = Rod(0.04, [3e-4, 3e-4, 2e-4], u_new, 41)
    # the one pass uses the unloaded tip frame of the *new* rod
    one = solver.solve(F, method="one_pass")
    np.testing.assert_allclose(one.positions, solve_rod(new_rod, F, method="one_pass").positions,
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(solver.unloaded_tip_rotation,
                               solve_rod(new_rod, np.zeros(3)).tip_rotation, rtol=0, atol=1e-13)
    exact = solver.solve(F)
    assert exact.converged
    np.testing.assert_allclose(exact.positions, solve_rod(new_rod, F).positions, rtol=0,
                               atol=1e-12)
