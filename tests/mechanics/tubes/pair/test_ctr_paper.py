"""The paper's Sec. IV-E example (reading note 7): our documented reading."""

import math

import numpy as np
import pytest

from flexteleop.mechanics.tubes.pair import (
    PAPER_SEC4E_INITIAL_JOINTS,
    PAPER_SEC4E_INITIAL_TIP_Z,
    PAPER_SEC4E_TARGET_Z,
    TubePair,
    forward_kinematics,
    inverse_kinematics,
)

N_MM2 = 1e-6  # N·mm² in N·m²


def test_composite_stiffness_is_the_papers_k_in_n_mm2():
    pair = TubePair.paper_sec4e()
    np.testing.assert_allclose(pair.stiffness_matrix, np.diag([300.0] * 3) * N_MM2, rtol=1e-15)
    assert pair.tube1 == pair.tube2  # balanced: straightens fully
    assert pair.tube1.EI == pair.tube1.GJ == 1.5e-4
    assert pair.curvature_range == (0.0, 15.0)


def test_initial_configuration_puts_the_tip_at_42_mm():
    pair = TubePair.paper_sec4e()
    t1, t2, ext = PAPER_SEC4E_INITIAL_JOINTS
    assert (t1, t2) == (math.pi / 3, -math.pi / 3)
    pos = forward_kinematics(pair, PAPER_SEC4E_INITIAL_JOINTS).position
    # balanced pair: |κ| = κ̄ cos((θ1 − θ2)/2) = 7.5 1/m along +y → bends in the x-z plane
    k = 15.0 * math.cos(math.pi / 3)
    assert pos[2] == pytest.approx(PAPER_SEC4E_INITIAL_TIP_Z, abs=1e-15)
    assert pos[0] == pytest.approx((1 - math.cos(k * ext)) / k, rel=1e-14)
    assert pos[1] == 0.0
    assert pair.limits.length_min <= ext <= pair.limits.length_max


def test_master_target_at_50_mm_is_reachable_with_the_analytic_joints():
    pair = TubePair.paper_sec4e()
    start = forward_kinematics(pair, PAPER_SEC4E_INITIAL_JOINTS).position
    target = np.array([start[0], start[1], PAPER_SEC4E_TARGET_Z])
    res = inverse_kinematics(pair, target, reference=PAPER_SEC4E_INITIAL_JOINTS)
    assert res.reached
    r, z = target[0], target[2]
    k = 2 * r / (r * r + z * z)  # circle through the base tangent to z
    ext = math.atan2(k * z, 1 - k * r) / k
    half = math.acos(k / 15.0)  # balanced pair: θ1,2 = ±γ/2, cos(γ/2) = k/κ̄
    np.testing.assert_allclose(res.solutions_rad_m[0], [half, -half, ext], rtol=1e-12)
    np.testing.assert_allclose(forward_kinematics(pair, res.solutions_rad_m[0]).position, target,
                               atol=1e-15)


def test_documented_niti_tube_design_is_consistent():
    # docs/ctr-kinematics.md: E = 56 GPa; inner 0.50/0.30 mm, outer 0.625/0.56 mm.
    E = 56e9
    tubes = {"inner": (0.50e-3, 0.30e-3), "outer": (0.625e-3, 0.56e-3)}
    pair = TubePair.paper_sec4e()
    # the docs' strains (2 digits) and the outer tube's strain-limited precurvature
    documented_strain = {"inner": 0.0038, "outer": 0.0047}
    for name, (od, idia) in tubes.items():
        EI = E * math.pi / 64 * (od**4 - idia**4)
        assert EI == pytest.approx(pair.tube1.EI, rel=0.01)
        strain = pair.tube1.precurvature * od / 2  # straightening a precurved tube
        assert strain == pytest.approx(documented_strain[name], abs=0.5e-4 + 1e-12)  # ½ digit
        assert strain < 0.06 / 10  # "far below" NiTi's 6-8 % recoverable strain
    assert pair.tube1.precurvature == pytest.approx(15.0)  # "at 15 1/m"
    assert 0.06 / (tubes["outer"][0] / 2) == pytest.approx(190.0, rel=0.02)  # "about 190 1/m"
    assert tubes["inner"][0] < tubes["outer"][1]  # the inner tube fits inside
