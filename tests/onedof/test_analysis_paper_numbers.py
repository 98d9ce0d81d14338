"""The findings of docs/analysis-1dof.md at the paper's values, recomputed from the
paper-only oracle (tests/oracles/onedof_paper.py) and compared with the analysis API.

Each documented number is asserted as written (to its printed digits) against the
oracle, and the library's value against the oracle to a tight tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from tests.oracles.onedof_paper import (
    PAPER_SEC_III,
    linear_model,
    llewellyn_eta,
    transmitted_ratio,
)

from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis.passivity import absolute_stability, worst_passive_termination
from flexteleop.onedof.analysis.transparency import transparency

PAPER = TeleoperatorParams.paper()
KE = 500.0


def _ratio(k, controller, omega):
    return transmitted_ratio(k, KE, controller, omega)


def _bandwidth(controller, k=PAPER_SEC_III, tol_db=3.0):
    dc = abs(_ratio(k, controller, [1e-9])[0])

    def dev(w):
        return abs(20.0 * math.log10(abs(_ratio(k, controller, [w])[0]) / dc)) - tol_db

    grid = np.logspace(-2, 3, 2000)
    first = next(i for i, w in enumerate(grid) if dev(w) >= 0.0)
    return brentq(dev, grid[first - 1], grid[first], xtol=1e-10)


@pytest.mark.parametrize(("controller", "written", "digits"),
                         [("proposed", 4.75, 2), ("conventional", 5.8, 1),
                          ("feedforward", 18.0, 0)])
def test_transparency_bandwidths(controller, written, digits):
    # docs/analysis-1dof.md: "proposed 4.75 rad/s (0.76 Hz), conventional 5.8 rad/s,
    # feed-forward 18 rad/s"
    bw = _bandwidth(controller)
    assert round(bw, digits) == written
    lib = transparency(LoopSpec.from_options(PAPER, controller=controller), ke=KE,
                       omega=np.logspace(-2, 3, 4000)).bandwidth_rad_s
    assert lib == pytest.approx(bw, rel=2e-3)  # the library's grid resolution
    if controller == "proposed":
        assert round(bw / (2 * math.pi), 2) == 0.76
        # "|Zt/Ze| is 0.745 of its DC value" at π rad/s; "kc4/kc3 = 1 s"
        r = abs(_ratio(PAPER_SEC_III, controller, [math.pi])[0]) / abs(
            _ratio(PAPER_SEC_III, controller, [1e-9])[0])
        assert round(r, 3) == 0.745
        assert PAPER_SEC_III["kc4"] / PAPER_SEC_III["kc3"] == 1.0
        # README "a 1 s time constant": the slowest pole of the loop on ke is real, −1/s
        poles = np.linalg.eigvals(linear_model(PAPER_SEC_III, KE, "proposed")[0])
        slowest = poles[np.argmax(poles.real)]
        assert slowest.imag == 0.0 and -1.0 / slowest.real == pytest.approx(1.0, rel=1e-3)


def test_proposed_violation_bands():
    # "violates the criterion in [0, 7.96] and [24.4, ∞) rad/s"
    def g(w):
        return llewellyn_eta(PAPER_SEC_III, np.array([w]))[0][0] - 1.0

    lo, hi = brentq(g, 1.0, 15.0, xtol=1e-10), brentq(g, 15.0, 100.0, xtol=1e-10)
    assert (round(lo, 2), round(hi, 1)) == (7.96, 24.4)
    eta, _ = llewellyn_eta(PAPER_SEC_III, np.logspace(-3, 8, 3000))
    w = np.logspace(-3, 8, 3000)
    assert np.all(eta[w < lo * (1 - 1e-6)] < 1.0) and np.all(eta[w > hi * (1 + 1e-6)] < 1.0)
    assert np.all(eta[(w > lo * (1 + 1e-6)) & (w < hi * (1 - 1e-6))] >= 1.0)
    # the library's all-ω verdict finds the same two bands
    r = absolute_stability(LoopSpec.from_options(PAPER))
    assert not r.absolutely_stable
    (a1, b1), (a2, b2) = r.violations
    assert a1 == pytest.approx(0.0, abs=1e-6) and b1 == pytest.approx(lo, rel=1e-4)
    assert a2 == pytest.approx(hi, rel=1e-4) and b2 == math.inf
    # the conventional loop is absolutely stable on the same wide grid
    eta_c, re_c = llewellyn_eta(PAPER_SEC_III, w, "conventional")
    assert np.all(eta_c >= 1.0 - 1e-9) and np.all(re_c >= -1e-15)


def _growth(k, term):
    """max Re s of the oracle's loop with fh = −mh p̈ − bh ṗ − kh p and the tip on (ke, be)."""
    kk = {**k, "m": k["m"] + term.get("mh", 0.0), "c": k["c"] + term.get("bh", 0.0)}
    a, b, _ = linear_model(kk, term.get("ke", 0.0), "proposed", be=term.get("be", 0.0))
    a = a - term.get("kh", 0.0) * np.outer(b[:, 0], np.eye(6)[0])
    return float(np.linalg.eigvals(a).real.max())


def test_worst_passive_termination_grows_and_hand_damping_removes_it():
    # "grows at 1.48 1/s (a 10⁴ N/m grip, tip free) and 1.79 N·s/m of operator damping
    # removes it" - the optimiser's termination (figure settings: 2 starts, seed 0),
    # its growth and the damping recomputed by the oracle
    wt = worst_passive_termination(LoopSpec.from_options(PAPER), n_starts=2, seed=0)
    t = wt.termination
    assert t["kh"] == pytest.approx(1e4) and t["ke"] == pytest.approx(0.0, abs=1e-3)
    g = _growth(PAPER_SEC_III, t)
    assert g == pytest.approx(wt.growth_rate_1_per_s, rel=1e-6)
    assert round(g, 2) == 1.48
    extra = brentq(lambda b: _growth(PAPER_SEC_III, {**t, "bh": t["bh"] + b}), 0.0, 100.0,
                   xtol=1e-10)
    assert round(extra, 2) == 1.79
    assert wt.damping_to_stabilise_Ns_per_m == pytest.approx(extra, rel=1e-3)
