"""Analysis figures: structure (axes, labels with units, lines) and their tables."""

import math

import numpy as np
import pytest
from tests.oracles.onedof_paper import PAPER_SEC_III, transmitted_ratio

from flexteleop.figures import FigureConfig, get_figure
from flexteleop.files.tables import UNIT_SUFFIXES

NAMES = ["transparency", "passivity", "gain-tradeoff", "stability-map", "digital-stability",
         "palpation", "force-scale-free"]


@pytest.fixture(scope="module")
def results():
    return {n: get_figure(n)(FigureConfig(progress=False)) for n in
            ("transparency", "passivity", "palpation", "force-scale-free")}


def test_all_registered():
    for n in NAMES:
        assert callable(get_figure(n))


@pytest.mark.parametrize("name", ["transparency", "passivity", "palpation",
                                  "force-scale-free"])
def test_figure_structure(results, name):
    r = results[name]
    assert r.name == name
    axes = r.figure.axes
    assert axes and any(a.get_xlabel() for a in axes)  # stacked axes share the x label
    for a in axes:
        assert "(" in a.get_ylabel() and ")" in a.get_ylabel()  # unit in the label
        assert a.get_lines() or a.collections
    for col in r.table:
        assert any(col.endswith(s) for s in UNIT_SUFFIXES)
    assert "##" in r.report


def test_transparency_summary_matches_formulas(results):
    s = results["transparency"].summary
    for k in ("proposed", "conventional", "feedforward"):
        assert math.isclose(s[k]["kt_dc_N_per_m"], s[k]["kt_formula_N_per_m"], rel_tol=1e-9)


def test_force_scale_free_summary(results):
    s = results["force-scale-free"].summary
    assert math.isclose(s["feedforward"]["force_ratio_sim"], 1.0, rel_tol=1e-4)
    assert math.isclose(s["proposed"]["force_ratio_sim"], 1 + 200 / 300, rel_tol=1e-4)


def test_transparency_at_the_probe_frequency_is_the_oracles(results):
    # |Zt/Ze| at π rad/s over its DC value, against the paper-only oracle's transfer
    # fh -> p (docs/analysis-1dof.md: 0.745)
    s = results["transparency"].summary
    for c in ("proposed", "conventional", "feedforward"):
        r = transmitted_ratio(PAPER_SEC_III, 500.0, c, np.array([1e-9, math.pi]))
        assert s[c]["ratio_at_pi_rad_s_over_dc"] == pytest.approx(abs(r[1]) / abs(r[0]),
                                                                  rel=1e-9), c
        assert s[c]["ratio_dc"] == pytest.approx(abs(r[0]), rel=1e-9), c
