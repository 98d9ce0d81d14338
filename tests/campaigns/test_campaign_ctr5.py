"""The 5-DOF robot's campaign: its cases run through the same case runner and metrics."""

from flexteleop.campaigns import load_campaign, run_case


def test_ctr5_campaign_case_runs_and_converges() -> None:
    camp = load_campaign("ctr5-gains")
    assert camp.n_cases == 6
    # the default gains, noise-free: the tip has settled on the step target by 0.5 s
    case = next(c for c in camp.cases()
                if dict(c.overrides)["controller.kc1"] == [8.0, 8.0, 80.0]
                and dict(c.overrides)["sensor.position_noise"] == 0.0)
    row = run_case(case)
    assert row["status"] == "ok", row
    assert row["stable_bool"] is True
    assert row["tracking_final_m"] < 1e-4  # the tracking figure's < 0.1 mm criterion
    assert row["tracking_max_m"] > 1e-3   # the 5.39 mm step was really made
