"""Llewellyn's criterion for all frequencies (issue 9, item 4).

The verdict must not stop at the end of a frequency grid: the exact high- and
low-frequency signs of the rational immittances decide beyond the Fujiwara root bounds.
Reference values come from an independent path: python-control's frequency response of
the closed-loop state space (not the dynamic stiffness the analysis uses), and an exact
rational-arithmetic evaluation of the state space's transfer function.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.passivity import absolute_stability, llewellyn
from flexteleop.onedof.linear import continuous_model

LOW_KC2 = {"kc1": 5000.0, "kc2": 2.5, "kc3": 2e4, "kc4": 5e3}


def eta_control(params: TeleoperatorParams, w: np.ndarray, controller: str = "proposed",
                derivative: str = "exact") -> np.ndarray:
    """η from python-control's frequency response of the state space [ṗ, q̇2] / [fh, fe]."""
    import control

    m = continuous_model(
        LoopSpec.from_options(params, controller=controller, derivative=derivative)
    )
    sys = control.ss(m.A, m.B, m.C[[3, 5], :], m.D[[3, 5], :])
    resp = sys.frequency_response(w)
    Y = np.moveaxis(np.asarray(resp.complex), -1, 0)  # (n, 2, 2)
    return llewellyn(Y)[2]


def test_low_kc2_gains_fail_above_1e4_rad_s():
    p = TeleoperatorParams.paper().with_overrides(LOW_KC2)
    r = absolute_stability(LoopSpec.from_options(p))
    assert r.method == "exact-asymptotes+grid"
    assert r.verdict_range_rad_s == (0.0, math.inf)
    assert not r.absolutely_stable
    assert len(r.violations) == 1
    lo, hi = r.violations[0]
    assert hi == math.inf
    assert 1.1e4 < lo < 1.15e4
    # independent evaluation: η < 1 above the edge, η >= 1 below, η ≈ 1 at it
    eta = eta_control(p, np.array([0.9 * lo, lo, 1.2e4, 1e5]))  # ascending (control sorts)
    assert eta[0] > 1.0
    assert eta[1] == pytest.approx(1.0, abs=1e-6)
    assert eta[2] < 1.0 and eta[2] == pytest.approx(0.95, abs=0.02)
    assert eta[3] == pytest.approx(0.13, abs=0.01)


def test_high_frequency_asymptote_matches_direct_evaluation():
    p = TeleoperatorParams.paper().with_overrides(LOW_KC2)
    r = absolute_stability(LoopSpec.from_options(p))
    w = 1e6
    asym = sum(c * w**k for c, k in r.eta_high_terms)
    assert asym == pytest.approx(float(eta_control(p, np.array([w]))[0]), rel=1e-3)
    assert r.min_eta < 0.01  # the infimum (η → 0 like 1/ω), not a grid minimum


def test_paper_gains_fail_down_to_zero_frequency():
    """η − 1 ≈ c ω² < 0 near DC: the band reaches ω = 0, not just the grid's end."""
    p = TeleoperatorParams.paper()
    r = absolute_stability(LoopSpec.from_options(p))
    assert not r.absolutely_stable
    assert r.violations[0][0] == 0.0
    c, k = r.eta_minus_one_low
    assert k == 2.0 and c < 0.0
    w = 0.05
    assert float(eta_control(p, np.array([w]))[0]) - 1.0 == pytest.approx(c * w**2, rel=1e-2)


def test_conventional_passes_for_all_frequencies():
    r = absolute_stability(LoopSpec.from_options(controller="conventional"))
    assert r.absolutely_stable and r.verdict_range_rad_s == (0.0, math.inf)
    c, k = r.eta_minus_one_low
    assert c > 0.0 and k == 2.0
    w = 0.05
    eta = float(eta_control(TeleoperatorParams.paper(), np.array([w]),
                            controller="conventional")[0])
    assert eta - 1.0 == pytest.approx(c * w**2, rel=1e-2)


def test_filtered_derivative_asymptote():
    """The filtered ḟm changes the asymptote to a constant η < 1 (independent check)."""
    p = TeleoperatorParams.paper().with_overrides(LOW_KC2)
    r = absolute_stability(LoopSpec.from_options(p, derivative="filtered"))
    assert not r.absolutely_stable and r.violations[-1][1] == math.inf
    w = 1e6
    asym = sum(c * w**k for c, k in r.eta_high_terms)
    ref = float(eta_control(p, np.array([w]), derivative="filtered")[0])
    assert asym == pytest.approx(ref, rel=1e-3)


def test_user_range_and_digital_verdicts_state_their_range():
    p = TeleoperatorParams.paper().with_overrides(LOW_KC2)
    r = absolute_stability(LoopSpec.from_options(p), omega_min=1.0, omega_max=1e4,
                           n_omega=100)
    assert r.method == "grid" and r.absolutely_stable
    assert r.verdict_range_rad_s == pytest.approx((1.0, 1e4))
    assert any("grid" in n for n in r.notes)
    rd = absolute_stability(LoopSpec.from_options(p, rate_hz=20000.0), n_omega=100)
    assert rd.method == "grid" and rd.verdict_range_rad_s[1] < math.pi * 20000.0


def test_kc2_zero_gains_pass_for_all_frequencies():
    """kc2 = 0 removes the 1/ω decay: a low-kc1 set passes for all ω (grid + exact)."""
    p = TeleoperatorParams.paper().with_overrides(
        {"kc1": 150.0, "kc2": 0.0, "kc3": 2200.0, "kc4": 58.0})
    r = absolute_stability(LoopSpec.from_options(p))
    assert r.absolutely_stable, r.violations
    w = np.logspace(-2, 7, 400)
    eta = eta_control(p, w)
    assert np.all(eta[w < 1e5] >= 1.0 - 1e-7)
