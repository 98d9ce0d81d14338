"""Softer and harder inclusions are both detectable (issue 9, item 7, 1-DOF)."""

from __future__ import annotations

import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.cli.main import cli
from flexteleop.onedof import TeleoperatorParams
from flexteleop.onedof.analysis.palpation import (
    InclusionTissue,
    max_detectable_soft_ratio,
    palpation,
)

P = TeleoperatorParams.paper()


def kt_proposed(ke: float) -> float:
    # 1/kt = 1/kc1 + 1/(ke (1 + kl/kc3))  (paper, after eq. (11))
    g, kl = P.gains, P.slave.kl
    return 1.0 / (1.0 / g.kc1 + 1.0 / (ke * (1.0 + kl / g.kc3)))


def test_soft_inclusion_is_detectable():
    r = palpation(P, InclusionTissue(500.0, 200.0))
    c = kt_proposed(200.0) / kt_proposed(500.0) - 1.0
    assert c < -0.5
    assert r.felt_contrast["proposed"] == pytest.approx(c, rel=1e-9)
    assert r.detectable["proposed"] and r.felt_direction["proposed"] == "softer"
    assert r.detectable["conventional"]  # −0.29: its magnitude beats 0.23 too


def test_max_detectable_soft_ratio_is_analytic():
    kb, wf = 500.0, 0.23
    g, kl = P.gains, P.slave.kl
    a = 1.0 + kl / g.kc3
    ref = 1.0 / (kb * a * (1.0 / ((1.0 - wf) * kt_proposed(kb)) - 1.0 / g.kc1))
    assert max_detectable_soft_ratio(P, kb) == pytest.approx(ref, rel=1e-9)
    assert max_detectable_soft_ratio(P, kb, weber_fraction=1.0) == 0.0


@settings(max_examples=40, deadline=None)
@given(ki=st.floats(10.0, 1e4))
def test_detectable_iff_magnitude_reaches_threshold(ki):
    r = palpation(P, InclusionTissue(500.0, ki), sites=[0.0], controllers=("proposed",))
    c = kt_proposed(ki) / kt_proposed(500.0) - 1.0
    assert r.detectable["proposed"] == (abs(c) >= 0.23)


def test_cli_reports_softer_inclusion():
    out = CliRunner().invoke(cli, ["analyze", "palpation", "--inclusion", "200",
                                   "--n-sites", "3", "--controller", "proposed"])
    assert out.exit_code == 0, out.output
    assert "detectable (softer)" in out.output and "NOT" not in out.output
