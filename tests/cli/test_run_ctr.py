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
        "run_fig11.csv", "run_fig11.json", "run_fig11.npz", "run_fig11.png"]
    assert not list(out.glob(".*"))  # no temporary files left
    assert json.loads((out / "run_fig11.json").read_text()) == summary
    assert SUMMARY_KEYS <= set(summary)
    assert summary["kind"] == "ctr" and summary["n_ticks"] == 21
    assert summary["duration_s"] == pytest.approx(0.02)
    assert summary["settling_time_s"] is None  # 20 ms is far too short to settle
    assert summary["counters"]["saturated"] == 0 and summary["master"] == "step"
    header = (out / "run_fig11.csv").read_text().splitlines()[0].split(",")
    assert tuple(header[: len(FIG11_COLUMNS)]) == FIG11_COLUMNS
    assert {"fs_x_N", "fs_y_N", "fs_z_N", "fe_x_N", "fe_y_N", "fe_z_N"} <= set(header)
    with np.load(out / "run_fig11.npz") as data:
        assert data["p_z_m"][0] == pytest.approx(0.050)  # the master has stepped
        assert summary["final_tip_error_m"] == pytest.approx(float(np.hypot(
            np.hypot(data["p_x_m"][-1] - data["q_x_m"][-1],
                     data["p_y_m"][-1] - data["q_y_m"][-1]),
            data["p_z_m"][-1] - data["q_z_m"][-1])))
    assert (out / "run_fig11.png").read_bytes()[:4] == b"\x89PNG"


def test_run_a_ctr_file_in_contact(tmp_path):
    f = tmp_path / "press.toml"
    f.write_text(PRESS)
    res = CliRunner().invoke(cli, ["--quiet", "run", str(f), "--out", str(tmp_path), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["source"] == str(f) and summary["environment"] == "PlaneTissue"
    assert summary["counters"]["contact_solves"] > 0
    with np.load(tmp_path / "run_press.npz") as data:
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


FIG11 = (Path(__file__).parents[2] / "src" / "flexteleop" / "scenarios" / "fig11.toml"
         ).read_text()


def _fail(tmp_path, text, capsys, *args):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(f), "--out", str(out), *args])
    err = capsys.readouterr().err
    assert info.value.code == 1 and err.startswith("error: ") and "Traceback" not in err
    assert not out.exists() or not list(out.iterdir())
    return err


def test_a_limit_cycling_run_exits_1_naming_the_tick_and_time(tmp_path, capsys):
    # issue 9 item 5: Kc1 = diag(100, 100, 80) N/m used to exit 0 with the tip 27 mm away
    text = FIG11.replace("kc1 = [8.0, 8.0, 80.0]", "kc1 = [100.0, 100.0, 80.0]")
    assert text != FIG11
    err = _fail(tmp_path, text, capsys)
    assert "fig11: diverging at tick 3 (t = 0.003 s)" in err
    assert "θ1 changed" in err or "θ2 changed" in err  # names the joint that jumped


def test_sensor_noise_of_a_millimetre_names_the_noise_and_the_tick(tmp_path, capsys):
    text = FIG11.replace("position_noise = 0.0 ", "position_noise = 1e-3 ")
    assert text != FIG11
    err = _fail(tmp_path, text, capsys, "--duration-s", "0.05")
    assert "position_noise = 0.001 m" in err and "tick 0 (t = 0 s)" in err
    assert "length: must be > 0" not in err


def test_the_npz_keeps_the_backbone_snapshots_asked_for(tmp_path):
    from flexteleop.ctr import kinematic_tip
    from flexteleop.mechanics.tubes.pair import PAPER_SEC4E_INITIAL_JOINTS, TubePair

    res = CliRunner().invoke(cli, ["--quiet", "run", "fig11", "--duration-s", "0.02",
                                   "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    with np.load(tmp_path / "run_fig11.npz") as data:
        # fig11.toml asks for 0.0 and 0.02 s within 20 ms; 41 plant nodes
        np.testing.assert_allclose(data["snapshot_times_s"], [0.0, 0.02])
        snaps = data["snapshots_m"]
        assert snaps.shape == (2, 41, 3)
        # at t = 0 the backbone is the unloaded arc of eq. (13): its tip is the kinematic tip
        tip0 = kinematic_tip(TubePair.paper_sec4e(), np.asarray(PAPER_SEC4E_INITIAL_JOINTS))
        np.testing.assert_allclose(snaps[0, -1], tip0, atol=1e-9)
        np.testing.assert_allclose(snaps[1, -1], [data["q_x_m"][-1], data["q_y_m"][-1],
                                                  data["q_z_m"][-1]], atol=1e-12)
    header = (tmp_path / "run_fig11.csv").read_text().splitlines()[0]
    assert "snapshot" not in header
