"""Forward kinematics of the tube pair against independent methods.

References: the moment balance written with explicit 3x3 matrices; the SE(3)
exponential by scipy.linalg.expm (R(s) = expm(s [u]x), r(s) = ∫ R e3 ds); an ODE
integration of dr/ds = R e3, dR/ds = R [u]x; a 40-digit Decimal evaluation of the series
of eq. (13) near zero curvature.
"""

import math
from decimal import Decimal, getcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from flexteleop.errors import ParameterError
from flexteleop.mechanics.tubes.pair import (
    JointLimits,
    PairTube,
    TubePair,
    backbone,
    forward_kinematics,
    forward_kinematics_many,
    resultant_curvature,
    tip_jacobian,
    tip_position_fast,
)
from flexteleop.mechanics.tubes.pair._kernels import sinc, versine

UNBALANCED = TubePair(
    PairTube(EI=2.0e-4, GJ=1.5e-4, precurvature=12.0, length=0.15),
    PairTube(EI=3.5e-4, GJ=2.7e-4, precurvature=20.0, length=0.12),
)
BALANCED = TubePair.balanced(EI=1.5e-4, GJ=1.5e-4, precurvature=15.0, length=0.1)
angles = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False)
lengths = st.floats(0.0, 0.12, allow_nan=False)


def skew(u):
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def rz(t):
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def se3_exp(u, s):
    """Pose at arc length s of the arc with body curvature u: expm of the SE(3) twist."""
    xi = np.zeros((4, 4))
    xi[:3, :3] = skew(u)
    xi[:3, 3] = [0.0, 0.0, 1.0]
    T = expm(s * xi)
    return T[:3, 3], T[:3, :3]


@given(angles, angles)
def test_resultant_curvature_is_the_moment_balance_with_matrices(t1, t2):
    pair = UNBALANCED
    K1 = np.diag([pair.tube1.EI, pair.tube1.EI, pair.tube1.GJ])
    K2 = np.diag([pair.tube2.EI, pair.tube2.EI, pair.tube2.GJ])
    k1 = rz(t1) @ [0.0, pair.tube1.precurvature, 0.0]  # eq. (12)
    k2 = rz(t2) @ [0.0, pair.tube2.precurvature, 0.0]
    want = np.linalg.solve(K1 + K2, K1 @ k1 + K2 @ k2)
    np.testing.assert_allclose(resultant_curvature(pair, t1, t2), want, rtol=0, atol=1e-13)


def test_balanced_pair_adds_when_aligned_and_cancels_when_opposed():
    np.testing.assert_allclose(resultant_curvature(BALANCED, 0.7, 0.7),
                               15.0 * np.array([-math.sin(0.7), math.cos(0.7), 0.0]), atol=1e-13)
    assert np.abs(resultant_curvature(BALANCED, 0.7, 0.7 + math.pi)).max() < 1e-14
    assert UNBALANCED.curvature_range == pytest.approx(
        (abs(2 * 12 - 3.5 * 20) / 5.5, (2 * 12 + 3.5 * 20) / 5.5))


def test_precurvature_about_plus_y_bends_towards_plus_x_and_theta_rotates_about_z():
    tip0 = forward_kinematics(BALANCED, [0.0, 0.0, 0.05]).position
    assert tip0[0] > 0 and abs(tip0[1]) < 1e-18 and tip0[2] > 0
    for t in (0.3, 2.0, -2.5):
        tip = forward_kinematics(BALANCED, [t, t, 0.05]).position
        np.testing.assert_allclose(tip, rz(t) @ tip0, atol=1e-16)


@settings(max_examples=25)  # scipy's expm costs 2-10 ms per call here
@given(angles, angles, lengths)
def test_tip_pose_equals_se3_exponential(t1, t2, ext):
    for pair in (UNBALANCED, BALANCED):
        u = resultant_curvature(pair, t1, t2)
        pose = forward_kinematics(pair, [t1, t2, ext])
        r, R = se3_exp(u, ext)
        np.testing.assert_allclose(pose.position, r, rtol=0, atol=1e-15)
        np.testing.assert_allclose(pose.rotation, R, rtol=0, atol=1e-13)


def test_tip_frame_equals_so3_exponential():
    u = resultant_curvature(UNBALANCED, 2.1, -0.3)
    pose = forward_kinematics(UNBALANCED, [2.1, -0.3, 0.09])
    np.testing.assert_allclose(pose.rotation, expm(0.09 * skew(u)), rtol=0, atol=1e-14)


def test_tip_pose_equals_ode_integration_of_the_rod_kinematics():
    u = resultant_curvature(UNBALANCED, 0.4, -1.9)

    def rhs(_s, y):
        R = y[3:].reshape(3, 3)
        return np.concatenate([R[:, 2], (R @ skew(u)).ravel()])

    sol = solve_ivp(rhs, (0.0, 0.11), np.concatenate([np.zeros(3), np.eye(3).ravel()]),
                    method="DOP853", rtol=1e-12, atol=1e-14)
    pose = forward_kinematics(UNBALANCED, [0.4, -1.9, 0.11])
    np.testing.assert_allclose(pose.position, sol.y[:3, -1], atol=1e-12)
    np.testing.assert_allclose(pose.rotation.ravel(), sol.y[3:, -1], atol=1e-10)


# --- the straight limit of eq. (13) (READING-NOTES item 6) ---------------------------

getcontext().prec = 50


def _hp_series(t, kind):
    """sin t / t or (1 − cos t)/t² by their Taylor series in 50-digit Decimal."""
    t = Decimal(t)
    t2 = t * t
    term = Decimal(1) if kind == "sinc" else Decimal(1) / 2
    total, n = term, 1
    while abs(term) > Decimal("1e-45"):
        a, b = (2 * n, 2 * n + 1) if kind == "sinc" else (2 * n + 1, 2 * n + 2)
        term = -term * t2 / (a * b)
        total += term
        n += 1
    return total


def _hp_tip(kx, ky, s):
    k = (Decimal(kx) ** 2 + Decimal(ky) ** 2).sqrt()
    t = k * Decimal(s)
    f = Decimal(s) ** 2 * _hp_series(t, "versine")
    z = Decimal(s) * _hp_series(t, "sinc")
    return [float(Decimal(ky) * f), float(-Decimal(kx) * f), float(z)]


@pytest.mark.parametrize("t", [0.0, 1e-12, 1e-9, 1e-6, 1e-4, 9.999999e-3, 1e-2, 1.0000001e-2,
                               0.05, 0.3, 1.0, 3.0, 6.0])
def test_sinc_and_versine_match_high_precision_series(t):
    assert sinc(t) == pytest.approx(float(_hp_series(t, "sinc")), rel=3e-16, abs=0)
    assert versine(t) == pytest.approx(float(_hp_series(t, "versine")), rel=3e-16, abs=0)
    assert sinc(-t) == sinc(t) and versine(-t) == versine(t)


@pytest.mark.parametrize("kappa", [0.0, 1e-9, 1e-7, 1e-4, 0.0999999, 0.1, 0.1000001, 1.0, 15.0])
def test_tip_near_zero_curvature_matches_high_precision(kappa):
    ext = 0.1  # the series branch switches at kappa * ext = 1e-2
    for th in (0.0, 0.9, -2.2):
        pair = TubePair.balanced(1e-4, 1e-4, kappa, 0.2) if kappa > 0 else \
            TubePair.balanced(1e-4, 1e-4, 0.0, 0.2)
        u = resultant_curvature(pair, th, th)
        got = forward_kinematics(pair, [th, th, ext]).position
        want = _hp_tip(u[0], u[1], ext)
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-300)  # a few ulps
        # ... and the frame is orthonormal to rounding
        R = forward_kinematics(pair, [th, th, ext]).rotation
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=2e-16)


def test_derivatives_are_continuous_through_the_straight_configuration():
    # d x / d κy = l²/2 and d² z / d κ² = −l³/3 at κ = 0 (series of eq. 13); central
    # differences straddling κ = 0 only agree with them if eq. (13) is smooth there.
    ext = 0.1
    pair = BALANCED
    # curvature k along +y by rotating a balanced pair: θ1 = −θ2 = acos(k / κ̄)
    def tip(k):
        th = math.acos(k / 15.0) if k >= 0 else math.pi - math.acos(-k / 15.0)
        return forward_kinematics(pair, [th, -th, ext]).position

    for h in (1e-3, 1e-5):
        dx = (tip(h)[0] - tip(-h)[0]) / (2 * h)
        assert dx == pytest.approx(ext**2 / 2, rel=1e-6)
    h = 1e-2
    d2z = (tip(h)[2] - 2 * tip(0.0)[2] + tip(-h)[2]) / h**2
    assert d2z == pytest.approx(-(ext**3) / 3, rel=1e-4)


def test_backbone_points_frames_and_tangent_are_consistent():
    q = [0.4, -1.9, 0.11]
    bb = backbone(UNBALANCED, q, n_nodes=201)
    u = bb.curvature
    assert bb.s[0] == 0 and bb.s[-1] == pytest.approx(0.11)
    np.testing.assert_allclose(bb.positions[0], 0.0, atol=0)
    np.testing.assert_allclose(bb.rotations[0], np.eye(3), atol=0)
    pose = forward_kinematics(UNBALANCED, q)
    np.testing.assert_allclose(bb.positions[-1], pose.position, atol=1e-16)
    np.testing.assert_allclose(bb.rotations[-1], pose.rotation, atol=1e-15)
    for i in (0, 57, 200):
        r, R = se3_exp(u, bb.s[i])
        np.testing.assert_allclose(bb.positions[i], r, atol=1e-15)
        np.testing.assert_allclose(bb.rotations[i], R, atol=1e-13)
    ds = bb.s[1] - bb.s[0]
    tangent_fd = (bb.positions[2:] - bb.positions[:-2]) / (2 * ds)
    k = np.hypot(u[0], u[1])  # central-difference error of a circle: (k ds)² / 6
    np.testing.assert_allclose(tangent_fd, bb.rotations[1:-1, :, 2], atol=(k * ds) ** 2 / 5)
    dets = np.linalg.det(bb.rotations)
    np.testing.assert_allclose(dets, 1.0, atol=1e-14)


def test_forward_kinematics_many_equals_single_calls():
    rng = np.random.default_rng(3)
    q = np.column_stack([rng.uniform(-4, 4, 50), rng.uniform(-4, 4, 50), rng.uniform(0, 0.1, 50)])
    many = forward_kinematics_many(UNBALANCED, q)
    single = np.array([forward_kinematics(UNBALANCED, qi).position for qi in q])
    np.testing.assert_array_equal(many, single)
    np.testing.assert_array_equal(tip_position_fast(UNBALANCED, *q[7]), single[7])


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: PairTube(EI=0.0, GJ=1.0, precurvature=1.0, length=0.1), "EI"),
        (lambda: PairTube(EI=1.0, GJ=-1.0, precurvature=1.0, length=0.1), "GJ"),
        (lambda: PairTube(EI=1.0, GJ=1.0, precurvature=-1.0, length=0.1), "precurvature"),
        (lambda: PairTube(EI=1.0, GJ=1.0, precurvature=1.0, length=math.nan), "length"),
        (lambda: PairTube(EI=math.inf, GJ=1.0, precurvature=1.0, length=0.1), "EI"),
        (lambda: PairTube.niti(EI=1.0, precurvature=1.0, length=0.1, poisson_ratio=0.7),
         "poisson_ratio"),
        (lambda: JointLimits(length_min=-0.1), "length_min"),
        (lambda: JointLimits(length_min=0.2, length_max=0.1), "length_max"),
        (lambda: JointLimits(theta1=(1.0, -1.0)), "theta1"),
        (lambda: JointLimits(theta2=(0.0,)), "theta2"),
        (lambda: JointLimits(theta2=(0.0, math.nan)), "theta2"),
        (lambda: TubePair.balanced(1.0, 1.0, 1.0, 0.1, JointLimits(length_max=0.2)),
         "length_max"),
        (lambda: TubePair(BALANCED.tube1, "tube"), "tube2"),
        (lambda: forward_kinematics(BALANCED, [0.0, 0.0]), "joints"),
        (lambda: forward_kinematics(BALANCED, [0.0, math.nan, 0.1]), "joints"),
        (lambda: forward_kinematics(BALANCED, [0.0, 0.0, -0.1]), "joints"),
        (lambda: forward_kinematics(BALANCED, [0.0, 0.0, 0.2], check_limits=True), "joints"),
        (lambda: forward_kinematics("pair", [0.0, 0.0, 0.1]), "pair"),
        (lambda: backbone(BALANCED, [0.0, 0.0, 0.1], n_nodes=1), "n_nodes"),
        (lambda: resultant_curvature(BALANCED, math.inf, 0.0), "theta1"),
        (lambda: forward_kinematics_many(BALANCED, [[0.0, 0.0, 0.1, 1.0]]), "joints"),
    ],
)
def test_bad_input_raises_parameter_error_naming_it(call, name):
    with pytest.raises(ParameterError, match=rf"^{name}:"):
        call()


def test_niti_default_torsional_stiffness():
    t = PairTube.niti(EI=1.3e-4, precurvature=10.0, length=0.1)
    assert t.GJ == pytest.approx(1.3e-4 / 1.3)
    limits = JointLimits(theta1=(-1.0, 1.0))
    pair = TubePair(t, t, limits)
    assert pair.limits.length_max == 0.1
    np.testing.assert_allclose(pair.stiffness_matrix, np.diag([2.6e-4, 2.6e-4, 2e-4]))
    with pytest.raises(ParameterError, match="^joints: theta1"):
        forward_kinematics(pair, [2.0, 0.0, 0.05], check_limits=True)
    forward_kinematics(pair, [1.0, 3.0, 0.05], check_limits=True)


def _fd_jacobian(pair, q, h):
    cols = []
    for e in np.eye(3):
        cols.append((forward_kinematics(pair, q + h * e).position
                     - forward_kinematics(pair, q - h * e).position) / (2 * h))
    return np.column_stack(cols)


@settings(max_examples=60)
@given(angles, angles, st.floats(0.001, 0.12))
def test_tip_jacobian_matches_central_differences(t1, t2, ext):
    q = np.array([t1, t2, ext])
    for pair in (UNBALANCED, BALANCED):
        np.testing.assert_allclose(tip_jacobian(pair, q), _fd_jacobian(pair, q, 1e-6),
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("delta", [0.0, 1e-9, 1e-5, 1e-2, 0.3])
def test_tip_jacobian_is_smooth_through_straight(delta):
    # balanced pair near θ1 − θ2 = π (k = 15 sin(δ/2)); also crosses the series switch
    q = np.array([0.3 + math.pi - delta, 0.3, 0.1])
    np.testing.assert_allclose(tip_jacobian(BALANCED, q), _fd_jacobian(BALANCED, q, 1e-6),
                               rtol=0, atol=1e-10)


@pytest.mark.parametrize("t", [0.0, 1e-6, 0.5, 1.9999, 2.0, 2.0001, 3.0])
def test_jacobian_helper_functions_match_high_precision(t):
    from flexteleop.mechanics.tubes.pair._kernels import _dsinc_over_t, _dversine_over_t

    getcontext().prec = 50
    td = Decimal(t)
    # sinc'(t)/t = Σ (−1)^n 2n t^(2n−2) / (2n+1)!
    # versine'(t)/t = Σ (−1)^n 2n t^(2n−2) / (2n+2)!
    s = v = Decimal(0)
    fs, fv, power = Decimal(6), Decimal(24), Decimal(1)
    for n in range(1, 40):
        p = power * (-1) ** n * 2 * n
        power *= td * td
        s += p / fs
        v += p / fv
        fs *= (2 * n + 2) * (2 * n + 3)
        fv *= (2 * n + 3) * (2 * n + 4)
    assert _dsinc_over_t(t) == pytest.approx(float(s), rel=1e-14)
    assert _dversine_over_t(t) == pytest.approx(float(v), rel=1e-14)
