"""Agreement with an independent solution: scipy solve_ivp shooting from the base.

The reference (flexteleop.bench._reference_rod) uses a global-frame state with R as nine
numbers, an adaptive DOP853 integration from base to tip and scipy.optimize.root on
the six base unknowns n(0), m(0): no code in common with the compiled tip-to-base
RKMK4 solver and its Newton iteration on the tip frame.
"""

import numpy as np
import pytest

from flexteleop.bench._reference_rod import solve_rod_scipy
from flexteleop.mechanics.rod import Rod, solve_rod

CASES = {
    "curved_tip_force": dict(
        rod=Rod.constant_curvature(0.05, [3e-4, 4e-4, 2e-4], [0.0, 15.0, 0.0], n_nodes=100),
        kw=dict(tip_force=[0.04, -0.03, 0.02])),
    "force_and_moment": dict(
        rod=Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [5.0, 10.0, 1.0], n_nodes=100),
        kw=dict(tip_force=[-0.02, 0.05, 0.01], tip_moment=[1e-3, 2e-3, -5e-4])),
    "distributed": dict(
        rod=Rod.constant_curvature(0.08, [3e-4, 3e-4, 3e-4], [0.0, 10.0, 0.0], n_nodes=100),
        kw=dict(tip_force=[0.0, 0.01, 0.0], distributed_force=[0.3, 0.0, -0.2])),
    "variable_precurvature": dict(
        rod=Rod(0.05, [3e-4, 3e-4, 1e-4],
                lambda s: np.array([5 * np.sin(80 * s), 20 * s / 0.05, 2.0]), n_nodes=100),
        kw=dict(tip_force=[0.03, 0.03, -0.02])),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_matches_scipy_shooting(name):
    rod, kw = CASES[name]["rod"], CASES[name]["kw"]
    R0 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    ours = solve_rod(rod, base_rotation=R0, base_position=[0.01, 0.0, 0.0], **kw)
    ref = solve_rod_scipy(rod, base_rotation=R0, base_position=[0.01, 0.0, 0.0], **kw)
    L = rod.length
    assert ours.converged
    assert np.max(np.abs(ours.positions - ref.positions)) < 1e-9 * L
    assert np.max(np.abs(ours.rotations - ref.rotations)) < 1e-8
    scale_n = 1.0 + np.max(np.abs(ref.internal_force))
    assert np.max(np.abs(ours.internal_force - ref.internal_force)) < 1e-8 * scale_n
    scale_m = np.max(np.abs(ref.internal_moment)) + 1e-12
    assert np.max(np.abs(ours.internal_moment - ref.internal_moment)) < 1e-7 * scale_m


def test_one_pass_is_the_ivp_with_the_unloaded_tip_frame():
    # The paper's one pass = the tip-frame IVP with the load rotated into the unloaded tip
    # frame; check it against scipy integrating that IVP from the base by shooting.
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 15.0, 0.0], n_nodes=100)
    F = np.array([0.04, -0.03, 0.02])
    one = solve_rod(rod, F, method="one_pass")
    Rt0 = solve_rod(rod, np.zeros(3)).tip_rotation
    F_applied = one.tip_rotation @ (Rt0.T @ F)  # what the one pass really applies
    ref = solve_rod_scipy(rod, F_applied)
    assert np.max(np.abs(one.positions - ref.positions)) < 1e-9 * rod.length
