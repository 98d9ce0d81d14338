"""Stability verdict: Euler's column and the two-tube snap against closed forms.

Two-tube closed form (Dupont, Lock, Itkowitz & Butler, IEEE T-RO 26(2) 2010, Sec. IV;
Webster, Romano & Cowan, IEEE T-RO 25(1) 2009; Gilbert, Hendrick & Webster, IEEE T-RO
32(1) 2016, eq. for two tubes): for two fully overlapping tubes of curved length L_c with
straight transmissions of length L_s, the relative twist ψ = θ_2 − θ_1 obeys
ψ'' = c sin ψ with c = (1 + ν) κ_1 κ_2 (ψ' = 0 at the free ends), and the robot has a
snap (the relative-rotation curve becomes S-shaped) iff
``√c L_s tan(√c L_c) > 1``; without transmission: ``√c L_c > π/2``.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from flexteleop.mechanics.tubes.torsional import PrecurvedSection, Tube, TubeRobot

NU = 0.3


def _pair(kappa: float, Lc: float, Ls: float) -> tuple[TubeRobot, list[float]]:
    L = Lc + Ls
    tubes = tuple(
        Tube(outer_radius_m=ro, inner_radius_m=ri, length_m=L, youngs_modulus_Pa=50e9,
             poisson_ratio=NU, sections=(PrecurvedSection(Lc, (0.0, kappa)),))
        for ro, ri in ((0.0005, 0.0004), (0.0006, 0.0005)))  # the closed form needs no ratio
    return TubeRobot(tubes, max_step_m=1e-3), [-Ls, -Ls]


def _critical_kappa(Lc: float, Ls: float) -> float:
    """κ at which √c L_s tan(√c L_c) = 1, c = (1+ν) κ² (identical curvatures)."""
    if Ls == 0.0:
        return float(np.pi / (2 * Lc * np.sqrt(1 + NU)))

    def g(k: float) -> float:
        sc = np.sqrt(1 + NU) * k
        return float(sc * Ls * np.tan(sc * Lc) - 1.0)

    hi = np.pi / 2 / (np.sqrt(1 + NU) * Lc) * (1 - 1e-9)
    return float(brentq(g, 1e-6, hi, xtol=1e-14))


@pytest.mark.parametrize(("Lc", "Ls"), [(0.1, 0.0), (0.06, 0.1)])
def test_tubes_two_tube_snap_threshold(Lc: float, Ls: float) -> None:
    """Verdict at ψ ≡ π (Δα = π) flips at the closed-form bifurcation curvature."""
    kc = _critical_kappa(Lc, Ls)

    def stable(k: float) -> bool:
        robot, beta = _pair(k, Lc, Ls)
        # the loop solver from rest lands on the symmetric equilibrium ψ ≡ π and keeps it
        # (robot.solve would look further for a stable one: see the test below)
        loop = robot.solver()
        loop.solve([0.0, np.pi], beta)
        sol = loop.solution()
        assert np.allclose(np.diff(sol.tube_angles, axis=1), np.pi, atol=1e-8)
        assert loop.check_stability() == sol.stable
        return sol.stable

    assert stable(0.98 * kc)
    assert not stable(1.02 * kc)
    lo, hi = 0.98 * kc, 1.02 * kc
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
    assert 0.5 * (lo + hi) == pytest.approx(kc, rel=2e-4)


def _closed_form_curve(psi_tip: float, c: float, Lc: float, Ls: float) -> float:
    """Δα that holds the tip relative angle at ψ_L (pendulum ψ'' = c sin ψ from the tip)."""
    sol = solve_ivp(lambda s, y: [y[1], c * np.sin(y[0])], (Lc, 0.0), [psi_tip, 0.0],
                    rtol=1e-12, atol=1e-14)
    psi0, dpsi0 = sol.y[:, -1]
    return float(psi0 - Ls * dpsi0)  # ψ(0) = Δα − β ψ'(0) with β = −L_s


def test_tubes_relative_rotation_curve_and_snap() -> None:
    """Sweep Δα with the warm-started solver: the curve follows the closed form, and a
    supercritical pair snaps at the fold of the closed-form curve."""
    Lc, Ls = 0.06, 0.1
    kc = _critical_kappa(Lc, Ls)
    k = 1.5 * kc
    c = (1 + NU) * k * k
    robot, beta = _pair(k, Lc, Ls)
    loop = robot.solver()
    dal = np.linspace(0.0, 2 * np.pi, 121)
    psi_tip = []
    fell_back, stable_after = [], []
    for d in dal:
        loop.solve([0.0, d], beta)
        fell_back.append(loop.last_fell_back)
        stable_after.append(loop.last_stable)
        sol = loop.solution()
        psi_tip.append(sol.tube_angles[-1, 1] - sol.tube_angles[-1, 0])
    psi = np.array(psi_tip)
    # every point lies on the closed-form curve
    for d, p in zip(dal, psi, strict=True):
        assert _closed_form_curve(p, c, Lc, Ls) == pytest.approx(d, abs=1e-8)
    jump = np.argmax(np.abs(np.diff(psi)))
    assert abs(psi[jump + 1] - psi[jump]) > 1.0  # the snap
    assert fell_back[jump + 1] and stable_after[jump + 1]  # detected, new branch stable
    assert not any(fell_back[1:jump + 1])
    # the fold: largest Δα on the lower branch (ψ_L < π) of the closed-form curve
    grid = np.linspace(0.5, np.pi - 1e-3, 400)
    curve = np.array([_closed_form_curve(p, c, Lc, Ls) for p in grid])
    fold = curve.max()
    assert dal[jump] <= fold + 1e-9 <= dal[jump + 1] + 1e-9
    # and the verdict: stable on the followed branch
    loop.solve([0.0, dal[jump]], beta)
    assert loop.check_stability()


def test_tubes_subcritical_pair_has_monotone_curve() -> None:
    Lc, Ls = 0.06, 0.1
    robot, beta = _pair(0.8 * _critical_kappa(Lc, Ls), Lc, Ls)
    loop = robot.solver()
    psi = []
    for d in np.linspace(0.0, 2 * np.pi, 41):
        loop.solve([0.0, d], beta)
        sol = loop.solution()
        assert sol.stable
        psi.append(sol.tube_angles[-1, 1] - sol.tube_angles[-1, 0])
    assert np.all(np.diff(psi) > 0)


def test_tubes_euler_column_buckling() -> None:
    """Straight tube, dead compressive tip load: unstable beyond π² EI / (4 L²)."""
    t = Tube(outer_radius_m=0.0005, inner_radius_m=0.0004, length_m=0.1,
             youngs_modulus_Pa=50e9, poisson_ratio=NU)
    robot = TubeRobot((t,), max_step_m=1e-3)
    Pc = np.pi**2 * t.bending_stiffness / (4 * 0.1**2)
    for f, expect in ((0.99, True), (1.01, False)):
        sol = robot.solve([0.0], [0.0], [0.0, 0.0, -f * Pc])
        assert sol.converged
        assert sol.stable is expect


def test_tubes_solve_from_rest_avoids_the_unstable_branch() -> None:
    """Supercritical pair at Δα = π: Newton from rest finds the unstable symmetric state;
    solve() detects it and returns a stable (asymmetric) equilibrium instead."""
    Lc, Ls = 0.06, 0.1
    robot, beta = _pair(1.5 * _critical_kappa(Lc, Ls), Lc, Ls)
    loop = robot.solver()
    loop.solve([0.0, np.pi], beta)
    assert not loop.check_stability()
    sol = robot.solve([0.0, np.pi], beta)
    assert sol.converged and sol.stable
    psi_tip = sol.tube_angles[-1, 1] - sol.tube_angles[-1, 0]
    assert abs(np.mod(psi_tip, 2 * np.pi) - np.pi) > 0.5


@pytest.mark.parametrize(("rotations", "groups", "force"), [
    ([0.0, 0.5, 3.0], [-0.15, -0.12], [0.0, 0.05, 0.0]),   # the 0.99446 vs 1.0 report
    ([0.0, 0.5, 3.0], [-0.15, -0.12], [0.0, 0.0, 0.0]),
    ([1.0, -2.0, 0.7], [-0.12, -0.10], [0.03, 0.0, -0.02]),
])
def test_tubes_margin_is_one_quantity_for_solve_and_loop_solver(
        rotations: list[float], groups: list[float], force: list[float]) -> None:
    """``solve().stability_margin`` and ``solver().stability()`` are one definition.

    The one-off solve keeps a tip rotation vector ω ≠ 0 among its unknowns, the loop
    solver folds it into the tip frame; the margin used to carry the exponential map's
    Jacobian determinant ``2(1 − cos|ω|)/|ω|²`` of the first (0.99446 against 1.0).
    Normalised, det U is exactly 1 at the tip (U(tip) = I) for both, and the two margins
    agree to the equilibrium tolerance.
    """
    robot = TubeRobot.from_toml("fig5")
    beta = robot.tube_translations(groups)
    sol = robot.solve(rotations, beta, force)
    loop = robot.solver()
    loop.solve(rotations, beta, force)
    stable, margin = loop.stability()
    assert stable == sol.stable
    assert margin == pytest.approx(sol.stability_margin, rel=1e-7)
    assert sol.stability_det[0] == pytest.approx(1.0, abs=1e-9)   # s = tip: U = I (FD)
    assert sol.stability_s[0] == pytest.approx(float(sol.s[-1]))
    assert sol.stability_margin == pytest.approx(float(np.min(sol.stability_det)))
