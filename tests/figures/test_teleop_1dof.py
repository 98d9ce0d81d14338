"""Figs. 3-4: structure of the drawing and numbers against the closed forms."""

import numpy as np
import pytest
from tests.oracles.onedof_paper import PAPER_SEC_III, digital_stability_threshold_hz

from flexteleop.figures import FigureConfig, figure_names, get_figure
from flexteleop.onedof import LoopSpec, TeleoperatorParams
from flexteleop.onedof.analysis import transmitted_impedance
from flexteleop.onedof.analysis.force_displacement import least_squares_slope
from flexteleop.onedof.analysis.steady_state import (
    conventional_transmitted_stiffness,
    proposed_transmitted_stiffness,
)

PAPER = TeleoperatorParams.paper()


@pytest.fixture(scope="module")
def figs():
    return {name: get_figure(name)(FigureConfig(progress=False)) for name in ("fig3", "fig4")}


def test_registered():
    assert {"fig3", "fig4"} <= set(figure_names())


@pytest.mark.parametrize("name", ["fig3", "fig4"])
def test_structure(figs, name):
    res = figs[name]
    assert res.name == name
    assert list(res.table)[:6] == ["t_s", "p_m", "fh_N", "q1_m", "q2_m", "fe_N"]
    (ax,) = res.figure.axes
    assert "[mm]" in ax.get_xlabel() and "[N]" in ax.get_ylabel()
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert any("operator" in lb for lb in labels)
    assert any("force on tissue" in lb and "-f_e" in lb for lb in labels)
    assert len(ax.get_lines()) >= 4
    assert res.summary["scenario"] == f"{name}.toml"  # the shipped file is the source
    assert "rate_Hz" in res.extra_tables["rate_scan"]


@pytest.mark.parametrize("name", ["fig3", "fig4"])
def test_numbers_against_closed_forms(figs, name):
    res, s = figs[name], figs[name].summary
    tab = res.table
    steady = tab["steady_bool"] > 0.5
    assert tab["t_s"][steady][0] == pytest.approx(s["t_discard_s"])
    # environment: -fe against q2 is the spring itself
    k_env, _ = least_squares_slope(tab["q2_m"][steady], -tab["fe_N"][steady])
    assert k_env == pytest.approx(500.0, rel=1e-9)
    # operator: slope over whole periods = Re K(j omega) of the linear closed loop
    # (independent complex solve). Tolerance 3e-4: residual transient <= 1e-4 of the
    # start-up response by construction of t_discard, plus FOH error ~1e-6.
    k_op, _ = least_squares_slope(tab["p_m"][steady], tab["fh_N"][steady])
    assert k_op == pytest.approx(s["operator_slope_N_per_m"], rel=1e-12)
    k_dyn = transmitted_impedance(LoopSpec(PAPER, s["controller"]), [np.pi], ke=500.0)[0]
    assert k_op == pytest.approx(k_dyn.real, rel=3e-4)
    if name == "fig3":
        kt = proposed_transmitted_stiffness(5000.0, 300.0, 200.0, 500.0)
        assert s["kt_analytic_static_N_per_m"] == pytest.approx(kt)
        assert s["force_ratio_analytic_static_1"] == pytest.approx(1 + 200 / 300)
        assert k_op > 500.0  # paper: larger than ke (force scale of eq. 8)
        assert abs(k_op / 500.0 - 1) < 0.25  # paper: close agreement
    else:
        kt = conventional_transmitted_stiffness(5000.0, 200.0, 500.0)
        assert s["kt_analytic_static_N_per_m"] == pytest.approx(kt)
        assert k_op < 200.0  # paper: more compliant than the link
    assert s["kt_simulated_static_N_per_m"] == pytest.approx(kt, rel=1e-6)


@pytest.mark.parametrize("name", ["fig3", "fig4"])
def test_digital_rate_findings(figs, name):
    d = figs[name].summary["digital"]
    assert d["spectral_radius_at_1kHz_1"] > 1.0
    assert d["simulated_at_1kHz"]["diverged"] is True
    assert d["simulated_below"]["diverged"] is True
    assert d["simulated_above"]["diverged"] is False
    # against the paper-only oracle's zero-order-hold loop (fig3: proposed, fig4:
    # conventional; the paper's gains, ke = 500 N/m), to the scan's rtol of 1e-4
    controller = {"fig3": "proposed", "fig4": "conventional"}[name]
    rate = digital_stability_threshold_hz(PAPER_SEC_III, 500.0, controller)
    assert d["slowest_stable_rate_hz"] == pytest.approx(rate, rel=2e-4)
    assert f"{d['slowest_stable_rate_hz']:.0f} Hz" in figs[name].report


def test_reports_set_claims_beside_numbers(figs):
    for res in figs.values():
        assert "| paper's claim | measured | verdict |" in res.report
        assert "not reproduced" not in res.report
