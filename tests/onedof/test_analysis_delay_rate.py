"""A delay changes the slowest stable rate (issue 9, item 3).

Cross-checked with the simulator's own closed loop
(:func:`~flexteleop.onedof.analysis.digital_rate.closed_loop_spectral_radius`), which
shares no code with the analysis model.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli
from flexteleop.errors import ParameterError
from flexteleop.onedof import TeleoperatorParams
from flexteleop.onedof.analysis.digital_rate import closed_loop_spectral_radius
from flexteleop.onedof.analysis.stability import delay_in_periods, rate_stability_threshold

P = TeleoperatorParams.paper()
TAU = 5e-4


@pytest.mark.parametrize("controller", ["proposed", "conventional"])
def test_delay_raises_the_slowest_stable_rate(controller):
    r0 = rate_stability_threshold(P, ke=500.0, controller=controller)
    r1 = rate_stability_threshold(P, ke=500.0, controller=controller, delay_s=TAU)
    assert r1 > 1.3 * r0
    n = round(r1 * TAU)
    assert n * 1.0 == pytest.approx(r1 * TAU)  # a whole number of periods
    # independent: the simulator's closed loop is stable at N periods, unstable at N - 1
    ok = closed_loop_spectral_radius(P, 500.0, controller, n / TAU, delay_samples=n)
    bad = closed_loop_spectral_radius(P, 500.0, controller, (n - 1) / TAU,
                                      delay_samples=n - 1)
    assert ok < 1.0 < bad


def test_delay_rounding():
    assert delay_in_periods(TAU, 5000.0, "up") == pytest.approx(6e-4)
    assert delay_in_periods(TAU, 2000.0, "up") == pytest.approx(TAU)
    with pytest.raises(ParameterError, match="delay_s"):
        delay_in_periods(TAU, 5000.0, "exact")
    with pytest.raises(ParameterError, match="delay_rounding"):
        delay_in_periods(TAU, 5000.0, "down")


def test_readme_example_runs_and_reports_the_delay():
    args = ["analyze", "digital-stability", "--rates-hz", "2000,5000,10000",
            "--delay-s", "0.0005", "--controller", "proposed"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert "0.6 ms" in r.output and "with a 0.0005 s delay: 12000 Hz" in r.output
    d = json.loads(CliRunner().invoke(cli, [*args, "--json"]).output)
    assert d["effective_delay_s"] == pytest.approx([5e-4, 6e-4, 5e-4])
    assert d["slowest_stable_rate_hz"]["proposed"] == pytest.approx(12000.0)
    # its own table: unstable at 500 N/m at 10 kHz, consistent with a threshold above it
    assert d["ke_max_N_per_m"]["proposed"][2] < 500.0
