"""Rod solver against closed-form solutions (small deflection, pure moment, eq. 13)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flexteleop.mechanics.rod import Rod, RodSolver, solve_rod


def _orth_err(R):
    return np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)))


@pytest.mark.parametrize("F", [1e-4, 1e-3, 1e-2])
def test_small_deflection_matches_FL3_over_3EI(F):
    # Linear theory: δ = F L³ / (3 EI). The geometric nonlinearity corrects it by a
    # relative O(α²), α = F L² / EI, so the tolerance scales with α² (the elastica
    # test checks the large-α regime to 1e-6).
    L, EI = 0.2, 0.5
    rod = Rod.straight(L, [EI, EI, 0.4], n_nodes=60)
    sol = solve_rod(rod, [0.0, F, 0.0])
    alpha = F * L**2 / EI
    expected = F * L**3 / (3 * EI)
    assert sol.tip_position[1] == pytest.approx(expected, rel=0.5 * alpha**2 + 1e-9)
    # shortening along z is second order: L − z ≈ ∫ ½ w′² ds = α² L / 15
    assert L - sol.tip_position[2] == pytest.approx(alpha**2 * L / 15, rel=alpha + 1e-6)
    # end slope F L² / (2 EI)
    slope = np.arctan2(sol.tip_rotation[1, 2], sol.tip_rotation[2, 2])
    assert slope == pytest.approx(alpha / 2, rel=0.5 * alpha**2 + 1e-9)


def test_uniform_distributed_load_small_deflection():
    # δ = q L⁴ / (8 EI) for a cantilever under a small uniform dead load.
    L, EI, q = 0.3, 2.0, 1e-3
    rod = Rod.straight(L, [EI, EI, 1.0], n_nodes=60)
    sol = solve_rod(rod, np.zeros(3), distributed_force=[q, 0.0, 0.0])
    alpha = q * L**3 / EI
    assert sol.tip_position[0] == pytest.approx(q * L**4 / (8 * EI), rel=alpha**2 + 1e-8)
    # base reaction: n(0) = F + q L
    assert sol.internal_force[0] == pytest.approx([q * L, 0.0, 0.0], abs=1e-15)


@pytest.mark.parametrize("axis", [0, 1])
def test_pure_end_moment_gives_arc_of_curvature_M_over_EI(axis):
    L, EI = 0.1, 0.02
    M = 0.3  # κ = 15 1/m, κL = 1.5 rad
    moment = np.zeros(3)
    moment[axis] = M
    rod = Rod.straight(L, [EI, EI, 0.01], n_nodes=80)
    sol = solve_rod(rod, np.zeros(3), tip_moment=moment)
    kappa = M / EI
    assert np.allclose(sol.curvature[:, axis], kappa, rtol=1e-10)
    # circle through the base, tangent to z: distance from the centre is 1/κ everywhere
    bend = np.zeros(3)
    bend[1 - axis] = 1.0 if axis == 1 else -1.0  # u_y > 0 bends to +x, u_x > 0 to −y
    centre = bend / kappa
    r = np.linalg.norm(sol.positions - centre, axis=1)
    assert np.allclose(r, 1 / kappa, rtol=1e-9)
    assert _orth_err(sol.rotations) < 1e-12


def _eq13_tip(kx, ky, ell):
    """Eq. (13) of the paper, written out independently: tip of an arc of curvature κ."""
    k = np.hypot(kx, ky)
    return np.array([
        ky * (1 - np.cos(ell * k)) / k**2,
        -kx * (1 - np.cos(ell * k)) / k**2,
        np.sin(ell * k) / k,
    ])


@given(
    kx=st.floats(-40.0, 40.0),
    ky=st.floats(-40.0, 40.0),
    ell=st.floats(0.01, 0.08),
)
def test_unloaded_precurved_rod_is_the_eq13_arc(kx, ky, ell):
    if np.hypot(kx, ky) < 1e-3:
        kx = 1e-3
    rod = Rod.constant_curvature(ell, [3e-4, 3e-4, 3e-4], [kx, ky, 0.0], n_nodes=50)
    for method in ("exact", "one_pass"):
        sol = solve_rod(rod, np.zeros(3), method=method)
        assert np.allclose(sol.tip_position, _eq13_tip(kx, ky, ell), atol=1e-12 + 1e-9 * ell)
        assert np.allclose(sol.curvature, [kx, ky, 0.0], atol=1e-12)
        assert np.allclose(sol.internal_force, 0.0) and np.allclose(sol.internal_moment, 0.0)


def test_frames_stay_orthonormal_under_large_3d_load():
    rod = Rod.constant_curvature(0.05, [3e-4, 4e-4, 2e-4], [5.0, 15.0, 2.0], n_nodes=200)
    sol = solve_rod(rod, [0.05, -0.08, 0.02], tip_moment=[1e-3, 0.0, 5e-4])
    assert sol.converged
    assert _orth_err(sol.rotations) < 1e-12
    # frames are consistent with the backbone: dr/ds = R e3 (central differences, O(h²))
    h = rod.element_length
    t = (sol.positions[2:] - sol.positions[:-2]) / (2 * h)
    assert np.allclose(t, sol.rotations[1:-1, :, 2], atol=5 * (h * 40) ** 2)
    # tip boundary condition, eq. (18), holds exactly for the exact method
    assert np.allclose(sol.internal_force[-1], [0.05, -0.08, 0.02], atol=1e-12)
    assert np.allclose(sol.internal_moment[-1], [1e-3, 0.0, 5e-4], atol=1e-14)
    assert np.allclose(sol.rotations[0], np.eye(3), atol=1e-13)  # base frame, eq. (18)


def test_constitutive_law_eq17_and_equilibrium():
    rod = Rod.constant_curvature(0.05, [3e-4, 4e-4, 2e-4], [0.0, 12.0, 0.0], n_nodes=101)
    F = np.array([0.02, 0.05, -0.01])
    sol = solve_rod(rod, F)
    # m_b = K (u − û)
    assert np.allclose(sol.internal_moment_body, rod.stiffness * (sol.curvature - [0, 12.0, 0]),
                       atol=1e-14)
    # global equilibrium of the segment [s, L]: m(s) = (r(L) − r(s)) × F, n(s) = F
    arm = sol.tip_position - sol.positions
    assert np.allclose(sol.internal_moment, np.cross(arm, F), atol=1e-12)
    assert np.allclose(sol.internal_force, F, atol=1e-11)  # conserved up to O(h⁴)


def test_base_pose_is_a_rigid_motion_of_the_solution():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 10.0, 0.0], n_nodes=60)
    c, s_ = np.cos(0.7), np.sin(0.7)
    Q = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array(
        [[1.0, 0.0, 0.0], [0.0, c, -s_], [0.0, s_, c]])
    b = np.array([0.01, -0.02, 0.03])
    F = np.array([0.03, 0.01, -0.02])
    ref = solve_rod(rod, F)
    moved = solve_rod(rod, Q @ F, base_rotation=Q, base_position=b)
    assert np.allclose(moved.positions, b + ref.positions @ Q.T, atol=1e-13)
    assert np.allclose(moved.rotations, Q @ ref.rotations, atol=1e-12)


def test_tip_frame_load_is_an_ivp_consistent_with_the_exact_solution():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 10.0, 0.0], n_nodes=60)
    F = np.array([0.05, 0.02, -0.03])
    ex = solve_rod(rod, F)
    Fb = ex.tip_rotation.T @ F
    ivp = solve_rod(rod, Fb, force_frame="tip")
    assert ivp.iterations == 0 and ivp.method == "tip_frame"
    assert np.allclose(ivp.positions, ex.positions, atol=1e-11)


def test_fast_solver_matches_solve_rod_and_warm_start_saves_work():
    rod = Rod.constant_curvature(0.05, [3e-4, 3e-4, 3e-4], [0.0, 10.0, 0.0], n_nodes=100)
    solver = RodSolver(rod, warm_start=True)
    F = np.array([0.02, 0.01, -0.01])
    ref = solve_rod(rod, F)
    a = solver.solve(F)
    assert np.allclose(a.positions, ref.positions, atol=1e-12)
    b = solver.solve(F * 1.001)
    assert b.converged and b.n_integrations < ref.n_integrations
    assert np.allclose(b.positions, solve_rod(rod, F * 1.001).positions, atol=1e-11)
    # a ramp (the predictor extrapolates the tip frame) and a jump back: still exact
    for k in [2, 3, 4, 5, 0]:
        Fk = F * (1.0 + 0.01 * k)
        got = solver.solve(Fk)
        assert got.converged
        assert np.allclose(got.positions, solve_rod(rod, Fk).positions, atol=1e-11)
    # fast path with node-sampled precurvature (what the controller feeds it)
    solver.set_precurvature(np.tile([0.0, 10.0, 0.0], (100, 1)))
    assert np.allclose(solver.tip_position(F), ref.tip_position, atol=1e-12)
