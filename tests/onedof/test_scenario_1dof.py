"""Scenario TOML files: shipped ones load and run; malformed ones fail with clear messages."""

import tomllib

import pytest

from flexteleop import ScenarioError
from flexteleop.onedof import KelvinVoigt, LinearSpring, SampledForce, Sinusoid
from flexteleop.scenarios import load_scenario, parse_scenario, shipped_scenarios

GOOD = """
[scenario]
name = "t"
duration_s = 0.5

[environment]
type = "spring"
ke = 500.0

[operator]
type = "sinusoid"
amplitude = 2.0
frequency_hz = 0.5
"""


def test_shipped_scenarios_load():
    assert {"fig3", "fig4", "palpation"} <= set(shipped_scenarios())
    fig3 = load_scenario("fig3")
    assert fig3.controller == "proposed" and fig3.rate_hz is None
    assert fig3.environment == LinearSpring(500.0)
    assert fig3.operator == Sinusoid(2.0, 0.5)
    assert load_scenario("fig4").controller == "conventional"
    palp = load_scenario("palpation")
    assert isinstance(palp.environment, KelvinVoigt) and palp.environment.unilateral
    assert palp.rate_hz == 10_000.0


def test_minimal_file_runs(tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(GOOD)
    sc = load_scenario(f)
    assert sc.params.as_dict()["kc1"] == 5000.0  # paper defaults
    res = sc.run()
    assert res.t_s[-1] == pytest.approx(0.5)


def test_samples_operator_resolves_csv_beside_the_file(tmp_path):
    (tmp_path / "f.csv").write_text("t_s,fh_N\n0,0\n1,1\n")
    f = tmp_path / "s.toml"
    f.write_text(GOOD.replace('type = "sinusoid"\namplitude = 2.0\nfrequency_hz = 0.5',
                              'type = "samples"\ncsv = "f.csv"'))
    assert isinstance(load_scenario(f).operator, SampledForce)


def _err(text):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(tomllib.loads(text), "x.toml")
    msg = str(info.value)
    assert msg.startswith("x.toml: ")
    return msg


@pytest.mark.parametrize(
    ("edit", "match"),
    [(lambda s: s + "\n[extra]\na = 1\n", r"unknown section \[extra\]"),
     (lambda s: s.replace("[operator]", "[operatorx]"), r"unknown section \[operatorx\]"),
     (lambda s: s.replace("duration_s = 0.5", "duration_s = 0.5\nspeed = 1"),
      r"\[scenario\] speed: unknown key"),
     (lambda s: s.replace("duration_s = 0.5", 'duration_s = "long"'),
      r"\[scenario\] duration_s: must be a number"),
     (lambda s: s.replace("duration_s = 0.5", "duration_s = -1.0"),
      r"\[scenario\] duration_s: must be > 0"),
     (lambda s: s.replace('name = "t"\n', ""), r"\[scenario\] name: missing"),
     (lambda s: s.replace("ke = 500.0", "ke = -5.0"), r"\[environment\] ke: must be > 0"),
     (lambda s: s.replace("ke = 500.0", "ke = true"), r"\[environment\] ke: must be a number"),
     (lambda s: s.replace("ke = 500.0", "kee = 5.0"), r"\[environment\] kee: unknown key"),
     (lambda s: s.replace('type = "spring"', 'type = "jelly"'), "unknown value 'jelly'"),
     (lambda s: s + "\n[params]\nke = 3.0\n", r"\[params\] ke: belongs to the \[environment\]"),
     (lambda s: s + "\n[params]\nkl = 0.0\n", r"\[params\] kl: must be > 0"),
     (lambda s: s + "\n[params]\nklx = 1.0\n", r"\[params\] klx: unknown key"),
     (lambda s: s + '\n[controller]\nname = "pid"\n', "unknown controller 'pid'"),
     (lambda s: s + "\n[controller]\ndelay_s = 0.001\n", "delay needs a digital controller"),
     (lambda s: s + "\n[controller]\nrate_hz = 0\n", r"\[controller\] rate_hz: must be > 0"),
     (lambda s: s.replace("amplitude = 2.0", "amplitude = nan"), "must be finite")],
)
def test_malformed_scenarios_name_section_and_key(edit, match):
    import re

    assert re.search(match, _err(edit(GOOD)))


def test_missing_section():
    text = GOOD[: GOOD.index("[operator]")]
    assert "missing section [operator]" in _err(text)


def test_invalid_toml_and_missing_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[scenario\nname=")
    with pytest.raises(ScenarioError, match="bad.toml: invalid TOML"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match="cannot read scenario.*shipped scenarios: .*fig3"):
        load_scenario(tmp_path / "none.toml")
