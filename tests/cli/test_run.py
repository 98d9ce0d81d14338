"""``flexteleop run``: files written atomically, JSON summary, failures leave nothing."""

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main

SCENARIO = """
[scenario]
name = "press"
description = "unilateral spring, constant push"
duration_s = 2.0
output_dt_s = 0.01

[controller]
name = "proposed"
rate_hz = 10000.0

[environment]
type = "unilateral_spring"
ke = 500.0
surface = 0.001

[operator]
type = "constant"
value = 1.0
"""


def test_run_writes_all_files_and_json(tmp_path):
    f = tmp_path / "press.toml"
    f.write_text(SCENARIO)
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["--quiet", "run", str(f), "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert sorted(p.name for p in out.iterdir()) == [
        "run_press.csv", "run_press.json", "run_press.npz", "run_press.png"]
    assert json.loads((out / "run_press.json").read_text()) == summary
    assert summary["controller"] == "proposed" and summary["rate_hz"] == 10000.0
    with np.load(out / "run_press.npz") as data:
        assert data["t_s"][-1] == pytest.approx(2.0)
        assert summary["final"]["fe_N"] == pytest.approx(float(data["fe_N"][-1]))
    assert (out / "run_press.csv").read_text().startswith("t_s,p_m,")
    assert (out / "run_press.png").read_bytes()[:4] == b"\x89PNG"
    assert not list(out.glob(".*"))  # no temporary files left


def test_run_shipped_scenario_by_name(tmp_path):
    res = CliRunner().invoke(cli, ["--quiet", "run", "palpation", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "run_palpation.csv").exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [(lambda s: s.replace("ke = 500.0", "ke = -1.0"), "[environment] ke"),
     (lambda s: s.replace("rate_hz = 10000.0", "rate_hz = 500.0").replace(
         "[operator]", "[params]\nkc2 = 5000.0\n\n[operator]"), "diverged"),
     (lambda s: s.replace("[operator]", "[operatr]"), "unknown section [operatr]")],
)
def test_failures_exit_nonzero_and_write_nothing(tmp_path, edit, message, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(edit(SCENARIO))
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(f), "--out", str(out)])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and message in err
    assert not out.exists() or not list(out.iterdir())


def test_failure_in_a_real_process(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "flexteleop.cli.main", "-q", "run",
                           str(tmp_path / "missing.toml"), "--out", str(out)],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert "missing.toml: cannot read scenario" in proc.stderr
    assert not out.exists()


def test_outputs_are_named_after_the_command_and_the_input_file(tmp_path):
    # `run palpation` and `analyze palpation` into one folder, and two files that share a
    # [scenario] name: nothing is overwritten (issue 18)
    runner = CliRunner()
    out = tmp_path / "out"
    assert runner.invoke(cli, ["-q", "run", "palpation", "--duration-s", "0.2",
                               "--out", str(out)]).exit_code == 0
    assert runner.invoke(cli, ["-q", "analyze", "palpation", "--n-sites", "3",
                               "--out", str(out)]).exit_code == 0
    for name in ("a", "b"):
        f = tmp_path / f"{name}.toml"
        f.write_text(SCENARIO.replace("duration_s = 2.0", "duration_s = 0.1"))
        res = runner.invoke(cli, ["-q", "run", str(f), "--out", str(out), "--json"])
        assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"run_{n}.{x}" for n in ("palpation", "a", "b") for x in ("csv", "npz", "png", "json")]
        + [f"analyze_palpation.{x}" for x in ("csv", "png", "json")])
    a, b = (json.loads((out / f"run_{n}.json").read_text()) for n in ("a", "b"))
    assert a["scenario"] == b["scenario"]  # the same [scenario] name, two sets of files
    assert a["provenance"]["files"] == [f"run_a.{x}" for x in ("csv", "npz", "png", "json")]
