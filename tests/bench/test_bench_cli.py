"""`flexteleop bench` reads as a user expects: suites named, missed targets flagged, every
row saying how it was measured. No timing is asserted (benchmarks are not tests)."""

from __future__ import annotations

import json
import time

import pytest
from click.testing import CliRunner

from flexteleop.bench.registry import BENCHMARKS, BenchRow, MeasuredTime, time_call
from flexteleop.cli.main import cli


@pytest.fixture
def fake_suite():
    def suite(repeats: int) -> list[BenchRow]:
        return [
            BenchRow("fake-suite", "fast op", MeasuredTime(1e-6, f"median of {repeats} calls"),
                     "slow reference", MeasuredTime(4e-6, "median of 2 calls"), target_s=2e-6),
            BenchRow("fake-suite", "slow op", 5e-3, target_s=1e-3, measured="worst of 9 ticks"),
            BenchRow("fake-suite", "untargeted op", 3e-6, measured="mean of 9 ticks"),
        ]

    BENCHMARKS.add("fake-suite", suite, "a suite made up for this test")
    yield "fake-suite"
    BENCHMARKS.remove("fake-suite")


def test_table_flags_the_missed_target_and_says_how_each_row_was_measured(fake_suite):
    res = CliRunner().invoke(cli, ["bench", fake_suite, "--repeats", "7"])
    assert res.exit_code == 0, res.output  # a missed target is not a failure
    lines = res.stdout.splitlines()
    fast = next(ln for ln in lines if "fast op" in ln)
    slow = next(ln for ln in lines if "slow op" in ln)
    free = next(ln for ln in lines if "untargeted op" in ln)
    assert " met " in fast and "MISSED" not in fast
    assert "MISSED" in slow and "MISSED" not in free and " met " not in free
    assert "median of 7 calls" in fast and "slow reference (median of 2 calls)" in fast
    assert "4.0x" in fast  # 4e-6 / 1e-6
    assert "worst of 9 ticks" in slow and "mean of 9 ticks" in free
    assert "targets: 1 of 2 met; 1 MISSED" in res.stdout
    assert "medians of" not in res.stdout  # no claim the rows do not all share


def test_json_rows_carry_the_verdict_and_the_measurement(fake_suite):
    res = CliRunner().invoke(cli, ["bench", fake_suite, "--repeats", "3", "--json"])
    rows = json.loads(res.stdout)
    assert [r["meets_target"] for r in rows] == [True, False, None]
    assert rows[0]["measured"] == "median of 3 calls"
    assert rows[0]["reference_measured"] == "median of 2 calls"
    assert rows[0]["speedup"] == pytest.approx(4.0)
    assert {"suite", "name", "median_s", "reference", "reference_median_s", "target_s"} <= set(
        rows[0])


def test_help_and_list_name_every_suite(fake_suite):
    runner = CliRunner()
    helptext = runner.invoke(cli, ["bench", "--help"]).stdout
    listing = runner.invoke(cli, ["bench", "--list"]).stdout
    for name in BENCHMARKS.names():
        assert name in helptext and name in listing
        assert BENCHMARKS.description(name), f"suite {name} has no description"
    assert "a suite made up for this test" in helptext


def test_no_reference_reads_like_a_note_to_ourselves():
    from flexteleop.bench import onedof, rod_ctr, tubes  # noqa: F401 (registers)

    texts = [BENCHMARKS.description(n) for n in BENCHMARKS.names()]
    texts += [onedof._OLD_SIMULATOR, rod_ctr.__doc__ or ""]
    assert not any("today's" in t for t in texts)


def test_time_call_says_how_many_samples_it_took():
    t = time_call(lambda: time.sleep(2e-3), repeats=3, warmup=0)
    assert isinstance(t, float) and t.measured == "median of 3 calls"
    fast = time_call(lambda: None, repeats=4, warmup=0)
    assert fast.measured.startswith("median of 4 means of ")  # looped: ~1 ms per sample
    assert time_call(lambda: time.sleep(2e-3), repeats=1, warmup=0).measured == "one call"


def test_runtime_rows_describe_one_run_not_medians(monkeypatch):
    from flexteleop.bench import runtime

    def fake(label, scenario, rate_hz, duration_s, *, realtime_priority=None):
        return runtime.RuntimeFigures(label, rate_hz, 1998, rate_hz, 1 / rate_hz, 1 / rate_hz,
                                      1 / rate_hz, 1e-5, 2e-5, 0, 2000, 0, ())

    monkeypatch.setattr(runtime, "measure_runtime", fake)
    monkeypatch.setenv(runtime.ENV_DURATION, "2")
    rows = runtime.suite(50)
    assert rows and all("of 1998 ticks of one 2 s run" in r.measured for r in rows)
    assert not any("median" in r.measured for r in rows)
