"""The shipped ``digital-1dof`` campaign reproduces the analytic stability boundary.

Reduced version: for a few (rate, delay) pairs of the shipped campaign, the stiffness
limit of the discrete closed-loop poles (``max_stable_stiffness``, the numbers of
``flexteleop analyze digital-stability``) is found, and the campaign's cases are run
at 0.7x and 1.4x of it. Simulated stability (``stable_bool``, from the time response
alone) must agree with the poles on both sides, and the simulator's tick-map spectral
radius with both.
"""

from __future__ import annotations

import importlib.resources
import tomllib

import numpy as np
import pytest

from flexteleop.campaigns import campaign_plot_data, parse_campaign, run_campaign, run_case
from flexteleop.onedof.analysis.stability import closed_loop_poles, max_stable_stiffness
from flexteleop.onedof.params import TeleoperatorParams
from flexteleop.onedof.spec import LoopSpec


def _params(camp):
    return TeleoperatorParams.paper().with_overrides(
        {k: float(v) for k, v in camp.base["params"].items()})


def _shipped():
    res = importlib.resources.files("flexteleop.campaigns") / "shipped" / "digital-1dof.toml"
    return tomllib.loads(res.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def reduced():
    data = _shipped()
    params = _params(parse_campaign(data, "digital-1dof.toml"))
    rows = []
    for rate, delay in [(1000.0, 0.0), (4000.0, 0.0), (1000.0, 0.001), (8000.0, 0.001)]:
        spec = LoopSpec.from_options(params, rate_hz=rate, delay_s=delay)
        ke_max = max_stable_stiffness(spec)
        assert 0.0 < ke_max < 1e8
        data["axes"] = {"environment.ke": [0.7 * ke_max, 1.4 * ke_max],
                        "controller.rate_hz": [rate], "controller.delay_s": [delay]}
        camp = parse_campaign(data, "digital-1dof.toml")
        for case in camp.cases():
            row = run_case(case)
            ke = row["environment.ke"]
            poles = closed_loop_poles(spec, ke=ke)
            rows.append((ke / ke_max, poles.stable, poles.margin, row))
    return params, rows


def test_simulated_stability_agrees_with_the_discrete_poles_on_both_sides(reduced):
    _, rows = reduced
    assert len(rows) == 8
    for ratio, poles_stable, margin, row in rows:
        assert row["status"] in ("ok", "diverged"), row["error"]
        assert poles_stable == (ratio < 1.0), (ratio, margin)
        assert row["stable_bool"] == poles_stable, (row, margin)
        assert row["stable_poles_bool"] == poles_stable
        if row["spectral_radius_1"] is not None:  # a diverged run has none
            assert (row["spectral_radius_1"] < 1.0) == poles_stable
            assert row["spectral_radius_1"] == pytest.approx(margin, abs=1e-6)


def _must_not_run(*args, **kwargs):
    raise AssertionError("the boundary was computed again")


def test_plot_data_of_a_small_digital_campaign_carries_the_analytic_boundary(tmp_path,
                                                                             monkeypatch):
    data = _shipped()
    data["axes"] = {"environment.ke": {"log": {"start": 300.0, "stop": 30000.0, "num": 3}},
                    "controller.rate_hz": [1000.0, 4000.0]}
    camp = parse_campaign(data, "digital-1dof.toml")
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"}
                      ) as cluster, Client(cluster) as client:  # no fixed port (xdist)
        run_campaign(camp, tmp_path, scheduler=client)
    seen = []
    pdata = campaign_plot_data(tmp_path, progress=lambda done, total: seen.append((done, total)))
    # progress counts every rate of the boundary, to the total announced
    assert seen and seen[-1][0] == seen[-1][1] == len(pdata.panels[0].boundary_y)
    assert [d for d, _ in seen] == list(range(1, len(seen) + 1))
    assert (pdata.metric, pdata.x, pdata.y) == ("stable_bool", "environment.ke",
                                                 "controller.rate_hz")
    (panel,) = pdata.panels
    assert panel.full_grid and panel.value.shape == (2, 3)
    params = _params(camp)
    for ke_b, rate in zip(panel.boundary_x, panel.boundary_y, strict=True):
        ref = max_stable_stiffness(LoopSpec.from_options(params, rate_hz=float(rate)))
        assert ke_b == pytest.approx(ref, rel=2e-3)
    # computed once: a second plot of the folder reads DIR/boundary-cache.json, whatever
    # the analysis would say now
    monkeypatch.setattr("flexteleop.onedof.analysis.stability.max_stable_stiffness",
                        _must_not_run)
    again = campaign_plot_data(tmp_path, progress=lambda done, total: seen.append(done))
    assert len(seen) == len(pdata.panels[0].boundary_y)  # nothing left to compute
    np.testing.assert_array_equal(again.panels[0].boundary_x, panel.boundary_x)
    np.testing.assert_array_equal(again.panels[0].boundary_y, panel.boundary_y)
    from flexteleop.plotting.campaign import plot_campaign

    fig = plot_campaign(pdata)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "environment.ke" and ax.get_ylabel() == "controller.rate_hz"
    assert ax.get_xscale() == "log"
    assert any(line.get_label() == "analytic boundary (poles)" for line in ax.get_lines())
    assert fig.axes[-1].get_ylabel() == "stable_bool"  # the colour bar
    import matplotlib.pyplot as plt

    plt.close(fig)
