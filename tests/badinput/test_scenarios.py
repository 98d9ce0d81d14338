"""Malformed TOML scenarios, 1-DOF and CTR: through `flexteleop run` (status 1, one
`error:` line naming file, section and key, nothing written) and through the API
(`load_scenario` then `run`: a FlexTeleopError subclass with the same message)."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexteleop.errors import FlexTeleopError, ScenarioError
from flexteleop.scenarios import load_scenario
from tests.badinput.conftest import check_refused, run_cli

ROOT = Path(__file__).resolve().parents[2]
ONEDOF = (ROOT / "src" / "flexteleop" / "scenarios" / "fig3.toml").read_text().replace(
    "duration_s = 24.0", "duration_s = 0.2")
CTR = (ROOT / "tests" / "data" / "ctr_short.toml").read_text()


def _sub(old: str, new: str):
    def edit(text: str) -> str:
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


# (case id, base text, edit, words the message must contain)
CASES = [
    # syntax
    ("syntax-bracket", ONEDOF, _sub("[params]", "[params"), ("invalid TOML",)),
    ("syntax-value", ONEDOF, _sub("kl = 200.0", "kl = "), ("invalid TOML",)),
    ("syntax-duplicate", ONEDOF, _sub("kl = 200.0", "kl = 200.0\nkl = 300.0"),
     ("invalid TOML",)),
    # wrong types
    ("type-duration", ONEDOF, _sub("duration_s = 0.2", 'duration_s = "long"'),
     ("[scenario] duration_s", "number")),
    ("type-param", ONEDOF, _sub("kl = 200.0", 'kl = "stiff"'), ("[params] kl", "number")),
    ("type-bool-param", ONEDOF, _sub("kl = 200.0", "kl = true"), ("[params] kl", "number")),
    ("type-name", ONEDOF, _sub('name = "fig3"', "name = 3"), ("[scenario] name", "string")),
    ("type-section", ONEDOF, _sub("[environment]\ntype", "environment = 1\n[x]\ntype"),
     ("environment",)),
    ("type-ctr-joints", CTR, _sub("joints = [", "joints = 3 #"), ("[slave] joints", "list")),
    ("type-ctr-joints-length", CTR, _sub("joints = [", "joints = [0.0, "),
     ("[slave] joints", "3")),
    # unknown keys, sections and names
    ("unknown-key", ONEDOF, _sub("kl = 200.0", "kl = 200.0\nstiffness = 1.0"),
     ("[params] stiffness", "known")),
    ("unknown-section", ONEDOF, _sub("[operator]", "[operatr]"),
     ("unknown section [operatr]", "known")),
    ("unknown-scenario-key", ONEDOF, _sub("output_dt_s", "bogus = 1\noutput_dt_s"),
     ("[scenario] bogus", "known")),
    ("unknown-environment", ONEDOF, _sub('type = "spring"', 'type = "jelly"'),
     ("[environment] type", "spring")),
    ("unknown-operator", ONEDOF, _sub('type = "sinusoid"', 'type = "wobble"'),
     ("[operator] type", "sinusoid")),
    ("unknown-controller", ONEDOF, _sub('name = "proposed"', 'name = "magic"'),
     ("controller", "proposed")),
    ("unknown-derivative", ONEDOF, _sub('derivative = "exact"', 'derivative = "psychic"'),
     ("derivative", "exact")),
    ("unknown-kind", ONEDOF, _sub("[scenario]\n", '[scenario]\nkind = "boat"\n'),
     ("kind", "1dof")),
    ("unknown-ctr-environment", CTR, _sub('type = "plane"', 'type = "cube"'),
     ("[environment] type", "plane")),
    ("unknown-ctr-preset", CTR, _sub('preset = "paper_sec4e"', 'preset = "nope"'),
     ("[tubes] preset", "paper_sec4e")),
    # missing sections and keys
    ("missing-operator", ONEDOF, lambda t: t.split("[operator]")[0],
     ("missing section [operator]",)),
    ("missing-environment", ONEDOF,
     lambda t: t.replace("[environment]", "[x]").replace("[x]", "#", 1)
     .replace('type = "spring"\nke = 500.0\nsurface = 0.0', ""),
     ("[environment]",)),
    ("missing-name", ONEDOF, _sub('name = "fig3"\n', ""), ("[scenario] name", "missing")),
    ("missing-duration", ONEDOF, _sub("duration_s = 0.2\n", ""),
     ("[scenario] duration_s", "missing")),
    ("missing-ctr-slave", CTR, _sub("[slave]\njoints", "[slavex]\njoints"),
     ("[slavex]",)),
    ("missing-ctr-master-end", CTR, _sub('end = ["tip", "tip", 0.050]', ""),
     ("[master] end", "missing")),
    # non-finite and non-physical values
    ("param-negative", ONEDOF, _sub("kl = 200.0", "kl = -200.0"), ("[params] kl", "> 0")),
    ("param-inf", ONEDOF, _sub("kl = 200.0", "kl = inf"), ("[params] kl", "finite")),
    ("param-nan", ONEDOF, _sub("kc1 = 5000.0", "kc1 = nan"), ("[params] kc1", "finite")),
    ("param-tiny", ONEDOF, _sub("kl = 200.0", "kl = 1e-300"), ("[params] kl", "between")),
    ("ke-negative", ONEDOF, _sub("ke = 500.0", "ke = -1.0"), ("[environment] ke", "> 0")),
    ("duration-negative", ONEDOF, _sub("duration_s = 0.2", "duration_s = -1.0"),
     ("[scenario] duration_s", "> 0")),
    ("duration-oversize", ONEDOF, _sub("duration_s = 0.2", "duration_s = 1e9"),
     ("duration_s", "limit")),
    ("rate-negative", ONEDOF, _sub('derivative = "exact"', "rate_hz = -5.0"),
     ("rate_hz", "> 0")),
    ("delay-continuous", ONEDOF, _sub('derivative = "exact"', "delay_s = 0.001"),
     ("delay_s", "rate_hz")),
    ("amplitude-nan", ONEDOF, _sub("amplitude = 2.0", "amplitude = nan"),
     ("[operator] amplitude", "finite")),
    ("name-path", ONEDOF, _sub('name = "fig3"', 'name = "../escape"'),
     ("[scenario] name", "file name")),
    ("ctr-rate-zero", CTR, _sub('name = "proposed"', 'name = "proposed"\nrate_hz = 0.0'),
     ("rate_hz", "> 0")),
    ("ctr-stiffness-negative", CTR, _sub("stiffness = 20.0", "stiffness = -20.0"),
     ("[environment] stiffness", "> 0")),
    ("ctr-gain-nan", CTR, _sub("kc1 = [8.0, 8.0, 80.0]", "kc1 = [8.0, nan, 80.0]"),
     ("[controller] kc1", "finite")),
    ("ctr-seed-negative", CTR, _sub("n_stations = 21", "n_stations = 21\nseed = -1"),
     ("[sensor] seed", ">= 0")),
    ("ctr-seed-huge", CTR, _sub("n_stations = 21", "n_stations = 21\nseed = 18446744073709551616"),
     ("seed", "4294967295")),
    ("ctr-stations", CTR, _sub("n_stations = 21", "n_stations = 2"),
     ("[sensor] n_stations", ">= 4")),
    ("ctr-noise-negative", CTR, _sub("n_stations = 21", "n_stations = 21\nposition_noise = -1"),
     ("position_noise", ">= 0")),
    ("ctr-duration-oversize", CTR, _sub("duration_s = 0.01", "duration_s = 1e9"),
     ("duration", "limit")),
    # out-of-range joints and unreachable targets
    ("ctr-joint-length-negative", CTR,
     _sub("joints = [1.0471975511965976, -1.0471975511965976, 0.04272755387327972]",
          "joints = [1.0, -1.0, -0.01]"), ("joints", "outside")),
    ("ctr-joint-length-beyond", CTR,
     _sub("joints = [1.0471975511965976, -1.0471975511965976, 0.04272755387327972]",
          "joints = [1.0, -1.0, 5.0]"), ("joints", "outside")),
    ("ctr-snapshot-late", CTR, _sub("snapshot_times_s = [0.0, 0.01]",
                                    "snapshot_times_s = [0.0, 5.0]"),
     ("snapshot_times_s", "duration_s")),
]


def _write(tmp_path: Path, base: str, edit) -> Path:
    f = tmp_path / "bad.toml"
    f.write_text(edit(base))
    return f


@pytest.mark.parametrize(("base", "edit", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_run_refuses_bad_scenario(tmp_path, base, edit, needles, out):
    f = _write(tmp_path, base, edit)
    line = check_refused(run_cli(["run", f], out), needles, out)
    assert "bad.toml" in line or "duration" in line or "rate_hz" in line


@pytest.mark.parametrize(("base", "edit", "needles"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_api_refuses_bad_scenario(tmp_path, base, edit, needles):
    f = _write(tmp_path, base, edit)
    with pytest.raises(FlexTeleopError) as info:
        load_scenario(f).run()
    message = str(info.value)
    for needle in needles:
        assert needle in message, message
    if isinstance(info.value, ScenarioError):
        assert "bad.toml" in message
