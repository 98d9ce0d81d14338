"""The exact solve returns the equilibrium on the branch of the unloaded shape (issue 9).

Checked against the elliptic-integral elastica (Bisshopp & Drucker 1945, in
tests/oracles/elastica.py), which is the branch connected to the straight rod: the tip
moves towards the load, monotonically in the load.
"""

import numpy as np
import pytest
from tests.oracles.elastica import elastica_tip

from flexteleop.mechanics.rod import Rod, RodSolver, solve_rod

L, EI, GJ = 0.1, 3e-4, 2.3e-4


def _rod(n=100):
    return Rod.straight(L, [EI, EI, GJ], n_nodes=n)


@pytest.mark.parametrize("force", [1.0, 2.0, 3.0])
def test_large_tip_force_bends_the_rod_towards_it(force):
    # Today's code returns tip x = −0.035 m for 2 N (another equilibrium), "converged".
    sol = solve_rod(_rod(), [force, 0.0, 0.0])
    dv, dh, _ = elastica_tip(force * L**2 / EI)
    assert sol.converged and sol.status == "converged" and sol.stable
    assert sol.tip_position[0] / L == pytest.approx(dv, rel=2e-5)
    assert (L - sol.tip_position[2]) / L == pytest.approx(dh, rel=2e-5)


def test_tip_deflection_grows_monotonically_with_the_load():
    xs = [solve_rod(_rod(60), [f, 0.0, 0.0]).tip_position[0] for f in np.linspace(0.1, 3, 9)]
    assert np.all(np.diff(xs) > 0)


def test_rod_solver_cold_and_after_a_load_jump_stay_on_the_branch():
    dv = elastica_tip(2.0 * L**2 / EI)[0]
    cold = RodSolver(_rod())
    assert cold.tip_position([2.0, 0.0, 0.0])[0] / L == pytest.approx(dv, rel=2e-5)
    warm = RodSolver(_rod(), warm_start=True)
    for f in (0.01, 0.011, 0.012):  # small loads, then a jump the warm start cannot bridge
        warm.tip_position([f, 0.0, 0.0])
    assert warm.tip_position([2.0, 0.0, 0.0])[0] / L == pytest.approx(dv, rel=2e-5)
    # and warm-started again from there, to the next load
    dv2 = elastica_tip(2.02 * L**2 / EI)[0]
    assert warm.tip_position([2.02, 0.0, 0.0])[0] / L == pytest.approx(dv2, rel=2e-5)


def test_solve_rod_fast_follows_the_branch():
    from flexteleop.mechanics.rod import solve_rod_fast

    out = np.empty((100, 21))
    res = solve_rod_fast(np.zeros((100, 3)), 1.0 / np.array([EI, EI, GJ]), L,
                         np.array([2.0, 0.0, 0.0]), np.zeros(3), np.eye(3), np.zeros(3), True,
                         1e-12, 50, out)
    assert res[4] == 0
    assert out[-1, 9] / L == pytest.approx(elastica_tip(2.0 * L**2 / EI)[0], rel=2e-5)


def test_the_other_equilibrium_is_found_unstable():
    # Newton started at the unloaded tip frame with the full 2 N load (what the solver
    # did before) lands on a looped equilibrium; the conjugate-point test rejects it.
    from flexteleop.mechanics.rod import _kernels as K
    from flexteleop.mechanics.rod._solve import _stability

    rod = _rod()
    uf, kinv, h = rod.element_precurvature(), 1.0 / rod.stiffness, rod.element_length
    packed = np.empty((100, 21))
    out = K.solve_kernel(uf, kinv, h, 100, np.array([2.0, 0.0, 0.0]), np.zeros(3),
                         np.zeros((1, 3, 3)), False, np.eye(3), np.zeros(3), np.eye(3),
                         K.MODE_NEWTON, 1e-12, 50, 1e-6, np.zeros((3, 3)), False, packed,
                         np.zeros(K.INFO_SIZE))
    assert out[4] == 0 and packed[-1, 9] < 0.0  # an equilibrium bent against the force
    index, _, _ = _stability(packed, uf, kinv, h, False)
    assert index is not None and index >= 1


def test_small_load_is_one_continuation_step():
    sol = solve_rod(_rod(), [0.01, 0.0, 0.0])
    assert sol.n_continuation_steps == 1 and sol.n_rejected_steps == 0
    assert sol.status == "converged"
    # docs/rod.md: the 50 mm rod of the one-pass table, one step up to α = 0.7, two at 1
    rod = Rod.straight(0.05, [3e-4] * 3, 100)
    assert solve_rod(rod, [0.7 * 3e-4 / 0.05**2, 0, 0]).n_continuation_steps == 1
    assert solve_rod(rod, [1.0 * 3e-4 / 0.05**2, 0, 0]).n_continuation_steps == 2


def test_continuation_work_for_the_2n_cantilever_is_bounded():
    # docs/rod.md quotes about 20 steps and 250 integrations for this case
    sol = solve_rod(_rod(), [2.0, 0.0, 0.0])
    assert 10 <= sol.n_continuation_steps <= 30
    assert sol.n_integrations <= 400
