"""Campaign files: checks on load, expansion into cases, content hashes, samples."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from flexteleop.campaigns import (
    METRICS,
    load_campaign,
    parse_campaign,
    run_case,
    shipped_campaigns,
)
from flexteleop.errors import ScenarioError


def _data(**sections):
    base = {"campaign": {"name": "t", "scenario": "fig3", "metrics": ["stable_bool"]},
            "fixed": {"scenario.duration_s": 0.5},
            "axes": {"environment.ke": [100.0, 200.0]}}
    for k, v in sections.items():
        if v is None:
            base.pop(k, None)
        elif isinstance(v, dict) and k in ("campaign", "fixed"):
            base[k] = {**base[k], **v}
        else:
            base[k] = v
    return base


def test_grid_and_log_axes_expand_in_order_last_axis_fastest():
    c = parse_campaign(_data(axes={"environment.ke": {"log": {"start": 10.0, "stop": 1000.0,
                                                               "num": 3}},
                                   "params.kc3": {"grid": {"start": 100.0, "stop": 300.0,
                                                           "num": 3}}}), "t.toml")
    cases = c.cases()
    assert c.n_cases == len(cases) == 9
    got = [tuple(v for _, v in case.overrides) for case in cases]
    want = [(ke, kc3) for ke in (10.0, 100.0, 1000.0) for kc3 in (100.0, 200.0, 300.0)]
    assert np.allclose(got, want, rtol=1e-12)
    assert [case.index for case in cases] == list(range(9))


def test_repeats_give_seeds_and_distinct_ids():
    c = parse_campaign(_data(campaign={"repeats": 3}), "t.toml")
    assert c.seeds == (0, 1, 2)
    assert len({case.id for case in c.cases()}) == 6


def test_case_id_is_a_content_hash_stable_across_loads_and_pickling():
    a = parse_campaign(_data(), "a.toml").cases()
    b = parse_campaign(_data(campaign={"name": "other"}), "b.toml").cases()
    assert [x.id for x in a] == [x.id for x in b]  # the name is not content
    c = parse_campaign(_data(fixed={"scenario.duration_s": 0.6}), "c.toml").cases()
    assert not {x.id for x in a} & {x.id for x in c}
    back = pickle.loads(pickle.dumps(a[1]))
    assert back == a[1] and back.id == a[1].id


def test_latin_hypercube_sample_has_one_point_per_stratum_and_is_seeded():
    sample = {"method": "lhs", "n": 8, "seed": 3,
              "axes": {"params.kc3": {"low": 100.0, "high": 900.0},
                       "params.kc1": {"low": 1e3, "high": 1e5, "scale": "log"}}}
    c1 = parse_campaign(_data(sample=sample, axes=None), "t.toml")
    c2 = parse_campaign(_data(sample=sample, axes=None), "t.toml")
    kc3 = np.array(c1.sample_axes[0].values)
    kc1 = np.array(c1.sample_axes[1].values)
    assert c1.sample_axes == c2.sample_axes
    # Latin hypercube: each of the n equal strata (log strata for kc1) holds one point
    assert sorted(np.floor((kc3 - 100.0) / 100.0).astype(int)) == list(range(8))
    assert sorted(np.floor((np.log10(kc1) - 3.0) / 0.25).astype(int)) == list(range(8))
    assert c1.n_cases == 8
    rnd = parse_campaign(_data(sample={**sample, "method": "random"}), "t.toml")
    assert rnd.n_cases == 16  # the sample is crossed with the grid
    assert all(100.0 <= v <= 900.0 for v in rnd.sample_axes[0].values)


@pytest.mark.parametrize(("patch", "where"), [
    ({"campaign": {"metrics": ["nope_m"]}}, "t.toml: [campaign] metrics: unknown metric"),
    ({"campaign": {"metrics": ["tip_settling_time_s"]}}, "is not defined for 1dof"),
    ({"campaign": {"scenario": "no-such-scenario"}}, "t.toml: [campaign] scenario:"),
    ({"axes": {"environment.kee": [1.0]}}, "t.toml: [axes] environment.kee: value 1.0 is "
                                           "refused: fig3.toml: [environment] kee: unknown "
                                           "key"),
    ({"axes": {"environment.kee": [1.0], "params.kc3": [300.0]}},
     "t.toml: [axes]: the first case (environment.kee = 1.0, params.kc3 = 300.0) is refused: "
     "fig3.toml: [environment] kee: unknown key"),
    ({"axes": {"environment.ke": [1.0, -2.0]}}, "t.toml: [axes] environment.ke: value -2.0 "
                                                "is refused"),
    ({"axes": {"environment.ke": [-5.0]}}, "[environment] ke: must be > 0, got -5.0"),
    ({"axes": {"environment.ke": [1.0, 1.0]}}, "[axes] environment.ke: duplicate value"),
    ({"axes": {"environment.ke": {"log": {"start": 0.0, "stop": 1.0, "num": 3}}}},
     "[axes.environment.ke.log] start: a log range needs"),
    ({"axes": {"environment.ke": {"grid": {"start": 1.0, "stop": 2.0}}}},
     "[axes.environment.ke.grid] num: missing"),
    ({"fixed": {"scenario.duration_s": -1.0}}, "t.toml: [fixed]: the base scenario"),
    ({"campaign": {"seeds": [1, 1]}}, "[campaign] seeds: duplicate seed"),
    ({"campaign": {"runner_options": {"a": 1}}}, "[campaign] runner_options: only with"),
    ({"plot": {"x": "params.kc9"}}, "[plot] x: unknown value"),
    ({"sample": {"n": 4, "axes": {"params.kc3": {"low": 5.0, "high": 1.0}}}},
     "[sample.axes.params.kc3] high: must be > low"),
    ({"bogus": {}}, "t.toml: unknown section [bogus]"),
])
def test_errors_name_file_section_and_key(patch, where):
    with pytest.raises(ScenarioError) as exc:
        parse_campaign(_data(**patch), "t.toml")
    assert where in str(exc.value)


def test_metric_names_carry_units():
    from flexteleop.files import UNIT_SUFFIXES

    for name in METRICS:
        assert name.endswith(UNIT_SUFFIXES), name


_MIXED = {"controller.rate_hz": [2000.0, 1000.0], "controller.delay_s": [0.0, 0.0005]}


def test_a_refused_combination_is_refused_at_load():
    # Each value alone is accepted (with the first value of the other axis); only the
    # combination (1 kHz, 0.5 ms) is not a whole number of periods.
    with pytest.raises(ScenarioError, match=r"\[axes\].*controller.rate_hz = 1000.0, "
                       r"controller.delay_s = 0.0005 is refused.*whole number"):
        parse_campaign(_data(fixed={"params.kc2": 50.0}, axes=_MIXED), "t.toml")


def test_run_case_failure_is_a_row_not_an_exception(monkeypatch):
    # Beyond CHECK_ALL_LIMIT combinations the load checks each value with the first
    # value of the other axes only; the refused combination then fails when it runs.
    monkeypatch.setattr("flexteleop.campaigns._spec.CHECK_ALL_LIMIT", 1)
    c = parse_campaign(_data(fixed={"params.kc2": 50.0}, axes=_MIXED), "t.toml")
    rows = [run_case(case) for case in c.cases()]
    assert [r["status"] for r in rows[:3]] == ["ok", "ok", "ok"]
    bad = rows[3]
    assert (bad["controller.rate_hz"], bad["controller.delay_s"]) == (1000.0, 0.0005)
    assert bad["status"] == "failed" and "whole number of controller periods" in bad["error"]
    assert bad["stable_bool"] is None
    assert all(r["error"] == "" for r in rows[:3])


def test_shipped_campaigns_load_and_stay_laptop_sized():
    names = shipped_campaigns()
    assert {"digital-1dof", "ctr-robustness"} <= set(names)
    for n in names:
        assert 0 < load_campaign(n).n_cases <= 500


def test_batch_size_keeps_scheduling_under_ten_percent_unless_capped():
    from flexteleop.campaigns._execute import _SIZING_MARGIN, OVERHEAD_TARGET, _batch_size

    target = OVERHEAD_TARGET / _SIZING_MARGIN  # sized with a margin below 10 %
    assert target <= 0.1
    for t_case in (1e-4, 1e-3, 3e-2, 2.0):
        for t_task in (1e-3, 5e-3, 2e-2):
            b = _batch_size(t_case, t_task, remaining=10**7, n_workers=4)
            assert t_task <= target * b * t_case * (1 + 1e-12)
            assert b == 1 or t_task > target * (b - 1) * t_case
    # a small campaign still spreads over every worker
    assert _batch_size(1e-4, 1e-2, remaining=8, n_workers=4) == 2


def _all_metrics(kind):
    return [m for m, spec in METRICS.items() if kind in spec.kinds]


def test_every_1dof_metric_on_a_periodic_spring_run():
    # a 0.5 Hz probe of a 500 N/m spring (paper Fig. 3 settings, 12 s)
    data = _data(campaign={"metrics": _all_metrics("1dof")},
                 fixed={"scenario.duration_s": 12.0}, axes={"environment.ke": [500.0]})
    (row,) = [run_case(c) for c in parse_campaign(data, "t.toml").cases()]
    assert row["status"] == "ok", row["error"]
    assert row["stable_bool"] is True and row["stable_poles_bool"] is True
    assert row["diverged_bool"] is False and row["spectral_radius_1"] < 1.0
    # the force-displacement slope of -fe on q2 is the spring itself
    assert abs(row["environment_stiffness_N_per_m"] - 500.0) < 1e-6 * 500.0
    # closed form: kt(ke) = 1 / (1/kc1 + 1/(ke (1 + kl/kc3))), contrast kt(2ke)/kt(ke) - 1
    kt = [1.0 / (1.0 / 5000.0 + 1.0 / (k * (1.0 + 200.0 / 300.0))) for k in (500.0, 1000.0)]
    assert abs(row["contrast_1"] - (kt[1] / kt[0] - 1.0)) < 1e-12
    for name in _all_metrics("1dof"):
        v = row[name]
        assert v is None or isinstance(v, bool | float), name


def test_every_ctr_metric_on_a_short_press():
    data = {"campaign": {"name": "c", "scenario": "ctr_press", "metrics": _all_metrics("ctr")},
            "fixed": {"scenario.duration_s": 0.3, "scenario.snapshot_times_s": []},
            "axes": {"sensor.position_noise": [0.0, 1e-5]}}
    camp = parse_campaign(data, "c.toml")
    rows = [run_case(c) for c in camp.cases()]
    assert [r["seed"] for r in rows] == [0, 0]
    for row in rows:
        assert row["status"] == "ok", row["error"]
        assert row["stable_bool"] is True
        assert row["tracking_max_m"] >= row["tracking_rms_m"] >= 0.0
        assert row["max_tip_force_N"] >= row["final_tip_force_N"] >= 0.0
        for name in _all_metrics("ctr"):
            v = row[name]
            assert v is None or isinstance(v, bool | float), name


@pytest.mark.parametrize(("rate", "why"), [
    (1e9, "accurate up to 200000 Hz"),          # simulate_1dof's rate bound
    (1000.5, "output_dt_s: must be a whole number of periods"),  # fig3's 1 ms output step
])
def test_a_rate_the_run_refuses_is_refused_at_load_naming_the_axis(rate, why):
    with pytest.raises(ScenarioError, match=r"\[axes\] controller.rate_hz: value") as exc:
        parse_campaign(_data(axes={"controller.rate_hz": [1000.0, rate]}), "t.toml")
    assert why in str(exc.value)


def test_a_run_too_large_for_memory_is_refused_at_load():
    with pytest.raises(ScenarioError, match=r"\[fixed\].*duration_s: the run needs .* GiB"):
        parse_campaign(_data(fixed={"scenario.duration_s": 1e7}), "t.toml")


def test_the_case_count_is_taken_before_the_grid_is_made():
    # 10^7 values: refused from num alone (making them and checking each would hang)
    huge = {"grid": {"start": 1.0, "stop": 2.0, "num": 10_000_000}}
    with pytest.raises(ScenarioError, match=r"num: 10000000 values: more than 2000000"):
        parse_campaign(_data(axes={"environment.ke": huge}), "t.toml")
    # 2000 x 2000 values, each axis short: the product is refused before any check
    two = {"environment.ke": {"grid": {"start": 1.0, "stop": 2.0, "num": 2000}},
           "params.kc3": {"grid": {"start": 1.0, "stop": 2.0, "num": 2000}}}
    with pytest.raises(ScenarioError, match=r"4000000 cases \(more than 2000000\)"):
        parse_campaign(_data(axes=two), "t.toml")


def test_cases_with_a_limit_makes_only_the_first():
    c = parse_campaign(_data(axes={"environment.ke": [100.0, 200.0, 400.0],
                                   "params.kc3": [300.0, 600.0]}), "t.toml")
    assert c.cases(4) == c.cases()[:4] and len(c.cases(100)) == c.n_cases == 6


def test_the_default_seed_key_is_where_the_base_scenario_takes_a_seed():
    # the CTR scenarios take [sensor] seed: repeats vary the sensor noise there
    ctr = load_campaign("ctr5-gains")
    assert ctr.seed_key == "sensor.seed"
    # a 1-DOF scenario has no [sensor] table (its runs are deterministic): no seed key,
    # and the seed is not written into the scenario
    one = parse_campaign(_data(campaign={"repeats": 2}), "t.toml")
    assert one.seed_key is None
    assert one.cases()[0].scenario_data() == one.cases()[1].scenario_data()
    # a seed key the scenario does not take is refused, naming it
    with pytest.raises(ScenarioError, match=r"\[campaign\] seed_key: sensor.seed does not "
                       r"take a seed"):
        parse_campaign(_data(campaign={"seed_key": "sensor.seed"}), "t.toml")
