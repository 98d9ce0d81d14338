"""``flexteleop run`` of CTR scenarios: files, JSON keys, duration override, clean failures."""

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main
from flexteleop.ctr.scenario import FIG11_COLUMNS

# the short test scenario (name "ctr_short", 10 ms), renamed "press"
PRESS = (Path(__file__).parents[1] / "data" / "ctr_short.toml").read_text().replace(
    'name = "ctr_short"', 'name = "press"').replace("snapshot_times_s = [0.0, 0.01]\n", "")

SUMMARY_KEYS = {
    "scenario", "kind", "description", "source", "controller", "rate_hz", "environment",
    "master", "duration_s", "n_ticks", "message", "wall_time_s", "step_m", "settling_band_m",
    "settling_time_s", "tip_settling_time_s", "final_tip_error_m", "max_tip_error_m",
    "final_tip_force_N", "max_tip_force_N", "final_master_force_N", "final", "counters",
    "initial_joints", "gains",
}


def test_run_fig11_by_name_with_a_short_duration(tmp_path):
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["--quiet", "run", "fig11", "--duration-s", "0.02",
                                   "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert sorted(p.name for p in out.iterdir()) == [
        "fig11.csv", "fig11.json", "fig11.npz", "fig11.png"]
    assert not list(out.glob(".*"))  # no temporary files left
    assert json.loads((out / "fig11.json").read_text()) == summary
    assert SUMMARY_KEYS <= set(summary)
    assert summary["kind"] == "ctr" and summary["n_ticks"] == 21
    assert summary["duration_s"] == pytest.approx(0.02)
    assert summary["settling_time_s"] is None  # 20 ms is far too short to settle
    assert summary["counters"]["saturated"] == 0 and summary["master"] == "step"
    header = (out / "fig11.csv").read_text().splitlines()[0].split(",")
    assert tuple(header[: len(FIG11_COLUMNS)]) == FIG11_COLUMNS
    assert {"fs_x_N", "fs_y_N", "fs_z_N", "fe_x_N", "fe_y_N", "fe_z_N"} <= set(header)
    with np.load(out / "fig11.npz") as data:
        assert data["p_z_m"][0] == pytest.approx(0.050)  # the master has stepped
        assert summary["final_tip_error_m"] == pytest.approx(float(np.hypot(
            np.hypot(data["p_x_m"][-1] - data["q_x_m"][-1],
                     data["p_y_m"][-1] - data["q_y_m"][-1]),
            data["p_z_m"][-1] - data["q_z_m"][-1])))
    assert (out / "fig11.png").read_bytes()[:4] == b"\x89PNG"


def test_run_a_ctr_file_in_contact(tmp_path):
    f = tmp_path / "press.toml"
    f.write_text(PRESS)
    res = CliRunner().invoke(cli, ["--quiet", "run", str(f), "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["source"] == str(f) and summary["environment"] == "PlaneTissue"
    assert summary["counters"]["contact_solves"] > 0
    with np.load(tmp_path / "press.npz") as data:
        # the tissue pushes the tip back (-z) with k · depth (unilateral plane, 20 N/m)
        depth = np.maximum(data["q_z_m"] - 0.0423, 0.0)
        np.testing.assert_allclose(-data["fe_z_N"], 20.0 * depth, rtol=1e-6, atol=1e-12)
        assert summary["max_tip_force_N"] == pytest.approx(float(np.max(-data["fe_z_N"])))


def test_one_line_report_unless_quiet(tmp_path):
    f = tmp_path / "press.toml"
    f.write_text(PRESS.replace("duration_s = 0.01", "duration_s = 0.002"))
    res = CliRunner().invoke(cli, ["run", str(f), "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert "press: 3 ticks" in res.output and "wrote" in res.output
    res = CliRunner().invoke(cli, ["-q", "run", str(f), "--out", str(tmp_path)])
    assert res.exit_code == 0 and res.output == ""


@pytest.mark.parametrize(
    ("edit", "args", "message"),
    [(lambda s: s.replace("stiffness = 20.0", "stiffness = -20.0"), [],
      "[environment] stiffness: must be > 0"),
     (lambda s: s.replace("[master]", "[master"), [], "invalid TOML"),
     # a very stiff tissue buckles the rod model at the first contact: fails mid-run
     (lambda s: s.replace("stiffness = 20.0", "stiffness = 1e5").replace("0.0423", "0.0421"),
      [], "buckling load"),
     (lambda s: s, ["--duration-s", "-1"], "--duration-s: must be > 0")],
)
def test_failures_exit_nonzero_and_write_nothing(tmp_path, edit, args, message, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(edit(PRESS))
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(f), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and message in err
    assert not out.exists() or not list(out.iterdir())


def test_duration_override_for_a_1dof_scenario(tmp_path):
    res = CliRunner().invoke(cli, ["--quiet", "run", "palpation", "--duration-s", "0.05",
                                   "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["kind"] == "1dof" and summary["duration_s"] == pytest.approx(0.05)
