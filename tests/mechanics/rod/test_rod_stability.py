"""Stability verdict (conjugate-point test) against the Euler load of a cantilever.

A clamped-free rod under a dead axial compression P stays straight; it is stable for
P L² < π² EI / 4 and loses stability there (Euler 1744; Timoshenko & Gere, Theory of
Elastic Stability, 2nd ed., 1961, Sec. 2.1). Above the k-th critical load
(2k − 1)² π² EI / (4 L²) of a bending direction the straight shape has k unstable modes in
it, so the stability index counts them.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.mechanics.rod import Rod, RodSolver, solve_rod

L = 0.1


def _euler(ei, k=1):
    return (2 * k - 1) ** 2 * np.pi**2 * ei / (4 * L**2)


@pytest.mark.parametrize("ratio, index", [(0.98, 0), (1.02, 2), (8.9, 2), (9.1, 4)])
def test_isotropic_cantilever_under_compression(ratio, index):
    # EI_x = EI_y: both bending directions buckle together (a double conjugate point,
    # which a sign test of det J alone would miss).
    rod = Rod.straight(L, [3e-4, 3e-4, 2.3e-4], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, -ratio * _euler(3e-4)])
    assert sol.converged
    np.testing.assert_allclose(sol.tip_position, [0.0, 0.0, L], atol=1e-15)
    assert sol.stability_index == index
    assert sol.stable is (index == 0)
    assert sol.status == ("converged" if index == 0 else "unstable")
    if index:
        assert "UNSTABLE" in sol.message


@pytest.mark.parametrize("ratio, index", [(0.99, 0), (1.01, 1), (5 / 3 * 0.99, 1),
                                          (5 / 3 * 1.01, 2)])
def test_anisotropic_cantilever_buckles_about_its_weak_axis_first(ratio, index):
    rod = Rod.straight(L, [3e-4, 5e-4, 2.3e-4], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, -ratio * _euler(3e-4)])
    assert sol.stability_index == index


def test_tension_and_lateral_loads_are_stable():
    rod = Rod.constant_curvature(L, [3e-4, 3e-4, 2.3e-4], [0.0, 8.0, 1.0], n_nodes=80)
    for f in ([0.0, 0.0, 5.0], [0.3, -0.2, 0.1], [0.0, 0.05, -0.05]):
        sol = solve_rod(rod, f)
        assert sol.status == "converged" and sol.stable and sol.stability_index == 0


def test_verdict_does_not_depend_on_the_grid_near_the_critical_load():
    for n in (30, 60, 120):
        rod = Rod.straight(L, [3e-4, 3e-4, 2.3e-4], n_nodes=n)
        assert solve_rod(rod, [0.0, 0.0, -0.995 * _euler(3e-4)]).stable
        assert not solve_rod(rod, [0.0, 0.0, -1.005 * _euler(3e-4)]).stable


def test_jacobi_frame_is_lagrangian_for_a_3d_loaded_curved_rod():
    # X(0)ᵀ P(0) is symmetric iff p = δm − ½ m × ξ is the momentum conjugate to ξ of the
    # second variation (docs/rod.md): an identity of the derivation. Numerically the
    # asymmetry is a discretisation error that falls like h⁴ (a wrong momentum: O(1)).
    from flexteleop.mechanics.rod import _kernels as K

    asym = []
    for n in (20, 40, 80):
        rod = Rod.constant_curvature(0.05, [3e-4, 2e-4, 1.5e-4], [3.0, 12.0, 2.0], n_nodes=n)
        solver = RodSolver(rod, tol=1e-13)
        solver.solve_raw(np.array([0.2, -0.1, -0.15]))
        xp = np.empty((2, 3, 3))
        K.stability_scan(solver.out, solver._uf, solver.kinv, solver.h, 30.0, xp)
        X, P = xp
        assert abs(X.T @ P).max() > 1e-2  # not trivially symmetric
        asym.append(np.abs(X.T @ P - P.T @ X).max() / (np.abs(X).max() * np.abs(P).max()))
    assert asym[2] < 1e-8
    assert asym[0] / asym[1] > 10 and asym[1] / asym[2] > 10


def test_shooting_jacobian_determinant_is_that_of_the_jacobi_fields():
    # J = −G(0) X(0) (docs/rod.md): the finite-difference Jacobian of the tip-frame
    # residual has det J = −det X(0), an independent route to the base value.
    from scipy.spatial.transform import Rotation

    from flexteleop.mechanics.rod import _kernels as K

    rod = Rod.constant_curvature(0.05, [3e-4, 2e-4, 1.5e-4], [3.0, 12.0, 2.0], n_nodes=80)
    F = np.array([0.2, -0.1, -0.15])
    sol = solve_rod(rod, F)
    uf, kinv, h = rod.element_precurvature(), 1.0 / rod.stiffness, rod.element_length
    RL = np.ascontiguousarray(sol.tip_rotation)
    bufs = (np.empty((80, 3, 3)), np.empty((80, 6)), np.empty((80, 3)), np.empty((79, 9)),
            np.empty((4, 3, 3)))

    def rho(w):
        R = np.ascontiguousarray(RL @ Rotation.from_rotvec(w).as_matrix())
        r = K._residual(uf, kinv, h, 80, F, np.zeros(3), R, np.zeros((1, 3, 3)), False,
                        np.eye(3), False, *bufs)
        return np.array(r[:3])

    eps = 1e-6
    J = np.column_stack([(rho(eps * e) - rho(-eps * e)) / (2 * eps) for e in np.eye(3)])
    packed = np.empty((80, 21))
    packed[:, 0:9] = sol.rotations.reshape(80, 9)
    packed[:, 9:12] = sol.positions
    packed[:, 12:15] = sol.internal_force
    packed[:, 15:18] = sol.internal_moment
    packed[:, 18:21] = sol.curvature
    xp = np.empty((2, 3, 3))
    K.stability_scan(packed, uf, kinv, h, 30.0, xp)
    assert np.linalg.det(J) == pytest.approx(-np.linalg.det(xp[0]), rel=1e-5)


def test_tip_moment_is_not_assessed():
    rod = Rod.straight(L, [3e-4, 3e-4, 2.3e-4], n_nodes=50)
    sol = solve_rod(rod, [0.0, 0.0, 0.0], tip_moment=[0.001, 0.0, 0.0])
    assert sol.converged and sol.stable is None and sol.stability_index is None
    assert "not assessed" in sol.message


def test_rod_solver_solve_and_stability_method():
    rod = Rod.straight(L, [3e-4, 3e-4, 2.3e-4], n_nodes=60)
    solver = RodSolver(rod, warm_start=True)
    assert solver.solve([0.0, 0.0, -2 * _euler(3e-4)]).status == "unstable"
    solver.solve_raw(np.array([0.0, 0.0, -0.5 * _euler(3e-4)]))
    assert solver.stability()[0] == 0
    sol = solver.solve([0.0, 0.0, -2 * _euler(3e-4)], check_stability=False)
    assert sol.stable is None and sol.status == "converged"


@pytest.mark.parametrize("ratio, index", [(0.99, 0), (1.01, 2)])
def test_heavy_column_buckles_at_greenhills_load(ratio, index):
    # A clamped vertical column under its own weight q (N/m) buckles at
    # q L³ / EI = (9/4) j², j the first zero of the Bessel function J_{−1/3}
    # (Greenhill 1881; Timoshenko & Gere 1961, Sec. 2.10: 7.837). Checks the distributed
    # (dead) load path of the stability test.
    from scipy.optimize import brentq
    from scipy.special import jv

    j = brentq(lambda x: jv(-1.0 / 3.0, x), 1.0, 2.5, xtol=1e-14)
    ei = 3e-4
    q_cr = 2.25 * j**2 * ei / L**3
    assert q_cr * L**3 / ei == pytest.approx(7.837, abs=1e-3)
    rod = Rod.straight(L, [ei, ei, 2.3e-4], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, 0.0], distributed_force=[0.0, 0.0, -ratio * q_cr])
    assert sol.converged and sol.stability_index == index


@pytest.mark.parametrize("ratio, status", [(1 - 1e-6, "converged"), (1.0, "not_unique"),
                                           (1 + 1e-6, "unstable")])
def test_euler_boundary_is_sharp(ratio, status):
    # at 100 nodes the discretisation moves the critical load by ~(kh)⁴ ≈ 1e-7 relative
    rod = Rod.straight(L, [3e-4, 5e-4, 2.3e-4], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, -ratio * _euler(3e-4)])
    assert sol.status == status
    assert sol.stable is (status == "converged")


def test_bifurcation_on_the_path_is_located_at_the_euler_load():
    # K_x < K_y: a simple crossing, so det J changes sign where the straight branch
    # passes the first Euler load; the continuation localises it to 1e-3 of the load.
    rod = Rod.straight(L, [3e-4, 5e-4, 2.3e-4], n_nodes=100)
    sol = solve_rod(rod, [0.0, 0.0, -1.2 * _euler(3e-4)])
    assert sol.status == "unstable" and sol.n_bifurcations == 1
    assert sol.bifurcation_load_fraction * 1.2 == pytest.approx(1.0, abs=2e-3)


def test_curved_rod_out_of_plane_buckling_perfect_and_imperfect():
    # A planar arc loaded in its plane loses stability out of plane (lateral buckling).
    # Perfect load: the planar branch continues, flagged unstable, with the bifurcation
    # at the same load whatever the final load. With a small lateral imperfection the
    # branch bends out of plane and stays stable: the imperfect rod's lateral deflection
    # is large beyond that load and small before it.
    rod = Rod.constant_curvature(0.1, [3e-4, 3e-4, 2.3e-4], [0.0, 20.0, 0.0], n_nodes=100)
    d = np.array([-1.0, 0.0, -1.0]) / np.sqrt(2.0)
    crit = []
    for f in (0.25, 0.29):
        perfect = solve_rod(rod, f * d)
        assert perfect.status == "unstable" and perfect.stability_index == 1
        assert perfect.n_bifurcations == 1
        crit.append(perfect.bifurcation_load_fraction * f)
        imperfect = solve_rod(rod, f * d + [0.0, 1e-4, 0.0])
        assert imperfect.status == "converged" and imperfect.stable
        assert abs(imperfect.tip_position[1]) > 0.01  # out of plane, ~cm
    assert crit[0] == pytest.approx(crit[1], abs=2e-3 * 0.29)
    assert 0.24 < crit[0] < 0.25  # quoted in docs/rod.md
    below = solve_rod(rod, 0.9 * crit[0] * d + [0.0, 1e-4, 0.0])
    assert below.stable and abs(below.tip_position[1]) < 0.002


@settings(max_examples=15, deadline=None)
@given(
    u=st.tuples(*[st.floats(-20.0, 20.0)] * 3),
    k=st.tuples(*[st.floats(1e-4, 5e-4)] * 3),
    f=st.tuples(*[st.floats(-0.1, 0.1)] * 3),
)
def test_jacobi_frame_is_lagrangian_for_any_dead_tip_force(u, k, f):
    # the identity XᵀP = PᵀX of the derivation holds for every equilibrium with a dead
    # tip force (to the discretisation error)
    from flexteleop.mechanics.rod import _kernels as K

    rod = Rod.constant_curvature(0.05, k, u, n_nodes=60)
    sol = solve_rod(rod, f, raise_on_failure=False)
    if not sol.converged:
        return
    count, _, max_dpsi, asym = K.stability_verdict(
        np.column_stack([sol.rotations.reshape(60, 9), sol.positions, sol.internal_force,
                         sol.internal_moment, sol.curvature]),
        rod.element_precurvature(), 1.0 / rod.stiffness, rod.element_length)
    assert asym < 1e-7 and max_dpsi < 1.0
    assert abs(count - round(count)) < 1e-6
