"""The numbers behind the stability-map, digital-stability and gain-tradeoff figures,
against computations that share only the paper's equations with the code
(tests/oracles/onedof_paper.py): eigenvalues of a state matrix built from eqs. (1)-(5),
Llewellyn's η of the two-port built from the same, and the spectral radius of a
zero-order-hold digital loop written from docs/controllers-1dof.md.

The README's "no gain set in the searched families passes for all frequencies while
keeping the low-frequency transparency within 10 %" and "about 5.3 kHz (proposed) or
7.5 kHz (conventional)" are checked here.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq
from tests.oracles.onedof_paper import (
    PAPER_SEC_III,
    digital_spectral_radius,
    digital_stability_threshold_hz,
    linear_model,
    llewellyn_eta,
)

from flexteleop.figures import FigureConfig, get_figure

KE = 500.0  # the paper's environment, N/m
#: The figures' low-kc2 gains, as their report prints them.
LOW_KC2 = {"kc1": 5000.0, "kc2": 2.5, "kc3": 20000.0, "kc4": 5000.0}
#: The screen grid the stability-map report states: 150 frequencies, 0.01-10^4 rad/s.
SCREEN = np.logspace(-2, 4, 150)


def _stable(k, ke=KE, controller="proposed", ff=None):
    a, _, _ = linear_model(k, ke, controller, ff=ff)
    return bool(np.linalg.eigvals(a).real.max() < 0.0)


def _kt_error(k):
    """|kt/ke − 1| from the paper's 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3)) (Sec. II-C)."""
    kt = 1.0 / (1.0 / k["kc1"] + 1.0 / (KE * (1.0 + k["kl"] / k["kc3"])))
    return abs(kt / KE - 1.0)


def _fails_llewellyn(k, omega):
    """True if the oracle finds a frequency of ``omega`` where the two-port is not
    absolutely stable (η < 1 or a negative Re y11 / Re y22)."""
    eta, re = llewellyn_eta(k, omega)
    return bool(np.any(eta < 1.0) or np.any(re < 0.0))


# -- stability map -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def stability_map_fig():
    return get_figure("stability-map")(FigureConfig(progress=False))


def test_stability_map_regions_are_the_eigenvalues_of_the_papers_loop(stability_map_fig):
    r = stability_map_fig
    for table, base, (xn, yn) in (
            (r.table, {}, ("kc3_N_per_m", "kc4_Ns_per_m")),
            (r.extra_tables["kc1_kc2"], {"kc3": LOW_KC2["kc3"], "kc4": LOW_KC2["kc4"]},
             ("kc1_N_per_m", "kc2_Ns_per_m"))):
        xs, ys = table[xn], table[yn]
        got = np.asarray(table["stable_bool"], dtype=bool)
        want = np.array([_stable({**PAPER_SEC_III, **base, xn[:3]: x, yn[:3]: y})
                         for x, y in zip(xs, ys, strict=True)])
        if not base:  # the (kc3, kc4) map has both regions
            assert want.any() and not want.all()
        np.testing.assert_array_equal(got, want)


def test_stability_map_screen_is_llewellyn_on_the_stated_grid(stability_map_fig):
    r = stability_map_fig
    # (kc3, kc4) at the paper's kc1 = kc2 = 5000: "no choice of the slave gains alone
    # passes even the screen" - every point has η < 1 somewhere on the grid
    t = r.table
    assert not np.any(t["absolutely_stable_bool"])
    sub = slice(None, None, 7)  # every 7th point: the claim is for all, spot-check the oracle
    for x, y in zip(t["kc3_N_per_m"][sub], t["kc4_Ns_per_m"][sub], strict=True):
        assert _fails_llewellyn({**PAPER_SEC_III, "kc3": x, "kc4": y}, SCREEN)
    # (kc1, kc2) at the low-kc2 slave gains: the screen is exactly the oracle's verdict,
    # and passes only at small kc2
    e = r.extra_tables["kc1_kc2"]
    ok = np.asarray(e["absolutely_stable_bool"], dtype=bool)
    want = []
    for x, y in zip(e["kc1_N_per_m"], e["kc2_Ns_per_m"], strict=True):
        k = {**PAPER_SEC_III, "kc3": LOW_KC2["kc3"], "kc4": LOW_KC2["kc4"], "kc1": x, "kc2": y}
        want.append(_stable(k) and not _fails_llewellyn(k, SCREEN))
    np.testing.assert_array_equal(ok, np.array(want))
    assert ok.any() and e["kc2_Ns_per_m"][ok].max() < 100.0
    assert r.summary["kc1_kc2"]["absolutely_stable_fraction"] == pytest.approx(ok.mean())


# -- digital stability ----------------------------------------------------------------------

def _oracle_threshold_hz(controller, k=PAPER_SEC_III):
    return digital_stability_threshold_hz(k, KE, controller)


@pytest.fixture(scope="module")
def digital_fig():
    return get_figure("digital-stability")(FigureConfig(progress=False))


@pytest.mark.slow
def test_slowest_stable_rates_equal_the_oracles_and_the_documented_values(digital_fig):
    s = digital_fig.summary["slowest_stable_rate_hz_ke500"]
    want = {c: _oracle_threshold_hz(c) for c in ("proposed", "conventional", "feedforward")}
    for c, f in want.items():
        assert s[c] == pytest.approx(f, rel=1e-4), c
    # docs/analysis-1dof.md "≈ 5.27 kHz (proposed, feed-forward) and ≈ 7.50 kHz
    # (conventional)"; README "about 5.3 kHz (proposed) or 7.5 kHz (conventional)"
    assert round(want["proposed"] / 1e3, 2) == round(want["feedforward"] / 1e3, 2) == 5.27
    assert round(want["conventional"] / 1e3, 2) == 7.50
    assert digital_fig.summary["slowest_stable_rate_hz_ke500_passive_gains"]["proposed"] == \
        pytest.approx(_oracle_threshold_hz("proposed", {**PAPER_SEC_III, **LOW_KC2}), rel=1e-4)
    # and the paper's gains are unstable at 1 kHz
    assert digital_spectral_radius(PAPER_SEC_III, KE, 1000.0, "proposed") > 1.0


@pytest.mark.slow
def test_stiffness_limits_without_delay_are_the_oracles(digital_fig):
    s = digital_fig.summary
    for c, limits in s["ke_max_N_per_m_delay0"].items():
        for rate, ke_max in zip(s["rate_hz"], limits, strict=True):
            def rho(ke, rate=rate, c=c):
                return digital_spectral_radius(PAPER_SEC_III, ke, float(rate), c)
            if ke_max is None:  # stable up to 1e8 N/m (where the undamped tip mode on a
                # stiff spring leaves |z| within round-off of 1)
                assert rho(1.0) < 1.0 and rho(1e4) < 1.0 and rho(1e8) < 1.0 + 1e-9
            elif ke_max == 0.0:  # unstable even on a soft contact
                assert rho(1.0) > 1.0
            else:
                assert rho(0.999 * ke_max) < 1.0 < rho(1.001 * ke_max), (c, rate, ke_max)


# -- gain trade-off -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tradeoff_fig():
    return get_figure("gain-tradeoff")(FigureConfig(progress=False))


#: Wide grid for the certificates of failure: any frequency with η < 1 suffices.
WIDE = np.logspace(-2, 8, 400)


def _family_1(r):
    t = r.table
    return [{**PAPER_SEC_III, "kc1": a, "kc2": b, "kc3": c, "kc4": d} for a, b, c, d in zip(
        t["kc1_N_per_m"], t["kc2_Ns_per_m"], t["kc3_N_per_m"], t["kc4_Ns_per_m"], strict=True)]


def _family_2(seed, n1, box1, n2, box2):
    """The kc2 = 0 family, drawn again as the report describes it: after the n1 sets of
    family 1 (log-uniform, one array per gain), n2 sets of (kc1, kc3, kc4) one by one."""
    rng = np.random.default_rng(seed)
    for lo, hi in box1.values():
        rng.uniform(lo, hi, n1)
    return [{**PAPER_SEC_III, "kc2": 0.0,
             **{g: float(10.0 ** rng.uniform(lo, hi)) for g, (lo, hi) in box2.items()}}
            for _ in range(n2)]


@pytest.mark.slow
def test_gain_tradeoff_errors_are_the_papers_formula(tradeoff_fig):
    sets = _family_1(tradeoff_fig)
    np.testing.assert_allclose(tradeoff_fig.table["transparency_error_1"],
                               [_kt_error(k) for k in sets], rtol=1e-12)


@pytest.mark.slow
def test_no_searched_gain_set_is_absolutely_stable_within_10_percent(tradeoff_fig):
    """README: "No gain set in the searched families passes for all frequencies while
    keeping the low-frequency transparency within 10 %." Every sampled set within 10 %
    is shown to fail by the oracle (a frequency with η < 1, or an unstable loop)."""
    r = tradeoff_fig
    s = r.summary
    sets = _family_1(r)
    assert s["best_transparency_error_absolutely_stable"] is None or \
        s["best_transparency_error_absolutely_stable"] >= 0.1
    close = [k for k in sets if _kt_error(k) < 0.1]
    assert len(close) > 50  # the family does reach the 10 % band
    for k in close:
        assert not _stable(k) or _fails_llewellyn(k, WIDE), k
    # the sets the figure calls absolutely stable for all ω pass the oracle's wide grid
    ok = np.asarray(r.table["absolutely_stable_bool"], dtype=bool)
    for k in (k for k, good in zip(sets, ok, strict=True) if good):
        assert _stable(k) and not _fails_llewellyn(k, WIDE), k
    fam = s["kc2_zero_family"]
    sets2 = _family_2(FigureConfig().seed, s["n_samples"], s["log10_box"], fam["n_samples"],
                      fam["log10_box"])
    close2 = [k for k in sets2 if _kt_error(k) < 0.1]
    assert close2
    for k in close2:
        assert not _stable(k) or _fails_llewellyn(k, WIDE), k
    if fam["best"] is not None:
        assert fam["best"]["transparency_error"] >= 0.1
        assert fam["best"]["transparency_error"] == pytest.approx(
            _kt_error({**PAPER_SEC_III, **fam["best"]}), rel=1e-12)
    # the paper's own gains: the formula's error, and not absolutely stable
    assert s["paper_gains"]["transparency_error"] == pytest.approx(_kt_error(PAPER_SEC_III))
    assert _fails_llewellyn(PAPER_SEC_III, WIDE)


@pytest.mark.slow
def test_gain_tradeoff_counts_and_bounds_as_documented(tradeoff_fig):
    """docs/analysis-1dof.md: "(240 of 240 in the gain-tradeoff sample)", "80 of 300
    sampled sets are absolutely stable for all ω, all with kc1 ≤ 161 N/m, so
    |kt/ke − 1| ≥ 0.756", and the low-kc2 gains' "η < 1 above 11 258 rad/s"."""
    r = tradeoff_fig
    s = r.summary
    screen = np.asarray(r.table["pass_grid_screen_bool"], dtype=bool)
    assert int(screen.sum()) == s["n_screen_pass_failing_to_infinity"] == 240
    # the oracle agrees with the screen (200 frequencies, 0.01-10^4 rad/s) and finds
    # each of the 240 failing at high frequency, η falling towards 0
    grid = np.logspace(-2, 4, 200)
    for k in (k for k, ok in zip(_family_1(r), screen, strict=True) if ok):
        eta, re = llewellyn_eta(k, grid)
        assert eta.min() >= 1.0 - 1e-7 and re.min() >= -1e-12, k
        hi, _ = llewellyn_eta(k, np.array([1e7, 1e8]))
        assert hi[1] < 1.0 and hi[1] < hi[0], k
    fam = s["kc2_zero_family"]
    assert (fam["n_absolutely_stable"], fam["n_samples"]) == (80, 300)
    assert round(fam["max_kc1_absolutely_stable"]) == 161
    best = {**PAPER_SEC_III, **{g: fam["best"][g] for g in ("kc1", "kc2", "kc3", "kc4")}}
    assert round(_kt_error(best), 3) == 0.756
    assert _stable(best) and not _fails_llewellyn(best, WIDE)
    # the low-kc2 gains: kt/ke = 0.917 and η crosses 1 at 11 258 rad/s
    low = {**PAPER_SEC_III, **LOW_KC2}
    assert round(1.0 - _kt_error(low), 3) == 0.917
    cross = brentq(lambda w: llewellyn_eta(low, np.array([w]))[0][0] - 1.0, 5e3, 5e4,
                   xtol=1e-6)
    assert round(cross) == 11258
    assert s["low_kc2_gains"]["violations_rad_s"][0][0] == pytest.approx(cross, rel=1e-6)


def test_the_low_kc2_gains_are_not_called_passing_anywhere():
    # Issue 18: REPORT.md shows the second gain set fails above ~1e4 rad/s, so no listing
    # may call it "gains that pass" (or "passive"). The verdict itself is checked against
    # the oracle's η above; here the words that describe it.
    from pathlib import Path

    from flexteleop.figures.registry import FIGURES

    eta, _ = llewellyn_eta({**PAPER_SEC_III, **LOW_KC2}, np.array([2e4, 1e5]))
    assert eta.max() < 1.0  # not absolutely stable: the words below must say so
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    row = next(line for line in readme.splitlines() if line.startswith("| `passivity` |"))
    description = FIGURES.description("passivity")
    for words in (row, description):
        assert "low-kc2" in words and "pass " not in words.replace("passivity", ""), words
