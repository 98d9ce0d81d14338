"""Limits of the torsional model: one tube = the rod solver; GJ -> inf = eqs. 12-13."""

from __future__ import annotations

import numpy as np
import pytest

from flexteleop.mechanics.rod import PiecewiseConstantCurvature, Rod, solve_rod
from flexteleop.mechanics.tubes.pair import JointLimits, TubePair, forward_kinematics
from flexteleop.mechanics.tubes.pair import PairTube as CtrTube
from flexteleop.mechanics.tubes.torsional import PrecurvedSection, Tube, TubeRobot


def _tube(L=0.163, pl=0.05, u=(10.0, 3.0), ro=0.000762, ri=0.00065, **kw):  # type: ignore[no-untyped-def]
    return Tube.with_precurved_tip(outer_radius_m=ro, inner_radius_m=ri, length_m=L,
                                   precurved_length_m=pl, precurvature_per_m=u,
                                   youngs_modulus_Pa=58e9, poisson_ratio=0.3, **kw)


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rod_for(t: Tube, exposed: float, n_nodes: int):  # type: ignore[no-untyped-def]
    ux, uy = t.sections[0].precurvature_per_m
    k = np.array([t.bending_stiffness, t.bending_stiffness, t.torsional_stiffness])
    start = exposed - t.sections[0].length_m
    pc = PiecewiseConstantCurvature(np.array([0.0, start, exposed]),
                                    np.array([[0.0, 0.0, 0.0], [ux, uy, 0.0]]))
    return Rod(exposed, k, pc, n_nodes=n_nodes)


@pytest.mark.parametrize("alpha", [0.0, 0.3, -2.0])
def test_tubes_one_tube_matches_rod_solver(alpha: float) -> None:
    """β = 0: the tube is the rod of flexteleop.mechanics.rod with base frame R_z(α)."""
    t = _tube()
    F = np.array([0.05, -0.03, 0.02])
    M = np.array([1e-3, 2e-3, -1.5e-3])
    sol = TubeRobot((t,)).solve([alpha], [0.0], F, M)
    # 1631 nodes puts the precurvature break (0.113 m) on a node (element 0.1 mm)
    rs = solve_rod(_rod_for(t, 0.163, 1631), F, tip_moment=M, base_rotation=_rz(alpha))
    assert sol.converged and sol.stable
    np.testing.assert_allclose(sol.tip_position_m, rs.tip_position, atol=1e-11)
    np.testing.assert_allclose(sol.tip_rotation, rs.tip_rotation, atol=1e-10)
    # internal loads at the base agree too (base frame)
    np.testing.assert_allclose(sol.internal_force[0], rs.internal_force[0], atol=1e-12)
    np.testing.assert_allclose(sol.internal_moment[0], rs.internal_moment[0], atol=1e-12)


def test_tubes_one_tube_transmission_twist() -> None:
    """β < 0: the rod's base angle is α − β m_z(0)/GJ (straight transmission, eq. of docs)."""
    t = _tube()
    beta = -0.05
    alpha = 0.4
    F = np.array([0.08, 0.05, 0.0])
    M = np.array([0.0, 0.0, 2e-3])
    sol = TubeRobot((t,)).solve([alpha], [beta], F, M)
    rod = _rod_for(t, 0.163 + beta, 1131)
    theta0 = alpha
    for _ in range(30):  # fixed point on the base angle: the coupling is weak
        rs = solve_rod(rod, F, tip_moment=M, base_rotation=_rz(theta0))
        mz = rs.internal_moment[0][2]
        theta0 = alpha - beta * mz / t.torsional_stiffness
    assert abs(theta0 - alpha) > 1e-3  # the transmission matters in this case
    np.testing.assert_allclose(sol.tip_position_m, rs.tip_position, atol=1e-11)
    np.testing.assert_allclose(sol.tip_rotation, rs.tip_rotation, atol=1e-10)
    np.testing.assert_allclose(sol.tube_angles[0, 0], theta0, atol=1e-10)


def test_tubes_stiff_torsion_reproduces_ctr_kinematics() -> None:
    """GJ -> inf, equal lengths: the torsion-free pair of eqs. 12-13 (mechanics.tubes.pair)."""
    L, ell = 0.2, 0.08  # total length, exposed (all precurved) length
    k1, k2 = 12.0, 9.0
    theta = (0.7, -1.9)
    errs = []
    factors = [1.0, 10.0, 100.0, 1000.0]
    for f in factors:
        tubes = []
        for ro, ri, k in ((0.0005, 0.0004, k1), (0.0007, 0.0006, k2)):
            base = _tube(L=L, pl=L, u=(0.0, k), ro=ro, ri=ri)
            g = base.shear_modulus * f
            tubes.append(Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=L,
                              youngs_modulus_Pa=58e9, shear_modulus_Pa=g,
                              sections=(PrecurvedSection(L, (0.0, k)),)))
        robot = TubeRobot(tuple(tubes), max_step_m=1e-3)
        sol = robot.solve(list(theta), [ell - L, ell - L])
        pair = TubePair(CtrTube(tubes[0].bending_stiffness, tubes[0].torsional_stiffness, k1, L),
                        CtrTube(tubes[1].bending_stiffness, tubes[1].torsional_stiffness, k2, L),
                        JointLimits())
        fk = forward_kinematics(pair, [theta[0], theta[1], ell])
        errs.append(float(np.linalg.norm(sol.tip_position_m - fk.position)))
    errs_a = np.array(errs)
    assert np.all(np.diff(errs_a) < 0)
    # the torsional correction is O(1/GJ): slope -1 on log-log
    slope = np.polyfit(np.log(factors), np.log(errs_a), 1)[0]
    assert -1.1 < slope < -0.9
    assert errs_a[-1] < 2e-3 * errs_a[0]
