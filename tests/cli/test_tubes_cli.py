"""``flexteleop tubes``: the robot's joints, the joint Jacobian, ``--out``, ``list``, IK start."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexteleop.cli.main import main
from flexteleop.mechanics.tubes.torsional import TubeRobot, shipped_robots

FIG5_JOINTS = "0,0.5,3,-0.15,-0.12"          # alpha_1..3 (rad), beta_1, beta_2_3 (m)
FIG5_ROT, FIG5_TRANS = "0,0.5,3", "-0.15,-0.12,-0.12"


def run_tubes_cli(capsys, *args):  # type: ignore[no-untyped-def]
    """Run `flexteleop tubes ARGS...`; return (exit code, stdout, stderr)."""
    try:
        main(["tubes", *args])
        code = 0
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_tubes_cli_robot_joints_equal_the_per_tube_form(capsys) -> None:  # type: ignore[no-untyped-def]
    code, out, err = run_tubes_cli(capsys, "solve", "fig5", "--joints-rad-m", FIG5_JOINTS,
                          "--tip-force-N", "0,0.05,0", "--json")
    assert code == 0, err
    d = json.loads(out)
    code, out2, err = run_tubes_cli(capsys, "solve", "fig5", "--rotations-rad", FIG5_ROT,
                           "--translations-m", FIG5_TRANS, "--tip-force-N", "0,0.05,0",
                           "--json")
    assert code == 0, err
    d2 = json.loads(out2)
    assert d["tip_position_m"] == d2["tip_position_m"]
    assert d["robot_joint_names"] == ["alpha_1", "alpha_2", "alpha_3", "beta_1", "beta_2_3"]
    assert d["robot_joints"] == [0.0, 0.5, 3.0, -0.15, -0.12]
    J = np.array(d["joint_jacobian"])
    assert J.shape == (6, 5) and len(d["jacobian_rows"]) == 6
    assert np.array(d["compliance"]).shape == (6, 6) and len(d["compliance_columns"]) == 6
    # the group column is the sum of its tubes' per-tube columns where these are two-sided
    # (tubes 2 and 3 end together: one-sided; the library's joint Jacobian is the oracle)
    sol = TubeRobot.from_toml("fig5").solve([0, 0.5, 3], [-0.15, -0.12, -0.12], [0, 0.05, 0])
    np.testing.assert_allclose(J, sol.joint_jacobian, atol=1e-15)
    # the rotation columns are the per-tube ones (same derivative, same grid)
    np.testing.assert_allclose(J[:, :3], np.array(d["jacobian"])[:, :3], atol=1e-12)


@pytest.mark.parametrize(("args", "msg"), [
    (("--joints", "0,0,0,-0.1"), "--joints"),                       # 4 of 5 joints
    (("--joints", FIG5_JOINTS, "--rotations-rad", FIG5_ROT), "not both"),
    ((), "alpha_1, alpha_2, alpha_3, beta_1, beta_2_3"),
])
def test_tubes_cli_joint_errors_name_the_option(capsys, args, msg) -> None:  # type: ignore[no-untyped-def]
    code, _, err = run_tubes_cli(capsys, "solve", "fig5", *args)
    assert code == 1 and err.startswith("error:") and msg in err


def test_tubes_cli_out_writes_the_backbone_with_provenance(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "bb"
    code, _, err = run_tubes_cli(capsys, "solve", "fig5", "--joints", FIG5_JOINTS,
                                 "--out", str(out))
    assert code == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["tubes_solve_fig5.json", "tubes_solve_fig5.npz", "tubes_solve_fig5_tube1.csv",
                     "tubes_solve_fig5_tube2.csv", "tubes_solve_fig5_tube3.csv"]
    sol = TubeRobot.from_toml("fig5").solve([0, 0.5, 3], [-0.15, -0.12, -0.12])
    header = (out / "tubes_solve_fig5_tube2.csv").read_text().splitlines()[0].split(",")
    assert header == ["s_m", "x_m", "y_m", "z_m", "theta_rad", "torsion_rad_per_m",
                      "n_x_N", "n_y_N", "n_z_N", "m_x_Nm", "m_y_Nm", "m_z_Nm"]
    t2 = np.loadtxt(out / "tubes_solve_fig5_tube2.csv", delimiter=",", skiprows=1)
    # tube 2 is present up to its end β_2 + L_2 = -0.12 + 0.2 m
    assert t2[-1, 0] == pytest.approx(0.08, abs=1e-12)
    t1 = np.loadtxt(out / "tubes_solve_fig5_tube1.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(t1[-1, 1:4], sol.tip_position_m, atol=1e-11)
    with np.load(out / "tubes_solve_fig5.npz") as z:
        np.testing.assert_allclose(z["positions_m"], sol.positions_m, atol=1e-15)
        prov = json.loads(str(z["provenance"]))
    assert prov["scenario"]["source"] == "fig5.toml" and "[[tube]]" in prov["scenario"]["toml"]
    assert "tubes_solve_fig5_tube1.csv" in prov["files"]
    summary = json.loads((out / "tubes_solve_fig5.json").read_text())
    assert summary["robot_joint_names"][-1] == "beta_2_3" and "provenance" in summary


def test_tubes_cli_out_is_checked_before_the_robot_is_read(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    f = tmp_path / "a_file"
    f.write_text("x")
    code, _, err = run_tubes_cli(capsys, "solve", "no_such_robot", "--joints", "0", "--out", str(f))
    assert code == 1 and "--out" in err and "no_such_robot" not in err


def test_tubes_cli_list_and_help_name_the_shipped_robots(capsys) -> None:  # type: ignore[no-untyped-def]
    code, out, _ = run_tubes_cli(capsys, "list", "--json")
    assert code == 0
    rows = json.loads(out)["robots"]
    assert [r["name"] for r in rows] == shipped_robots()
    assert {"rucker2010", "timclab_3tube"} <= {r["name"] for r in rows}
    fig5 = next(r for r in rows if r["name"] == "fig5")
    assert fig5["joint_names"][-1] == "beta_2_3" and fig5["n_tubes"] == 3
    code, out, _ = run_tubes_cli(capsys, "--help")
    assert code == 0 and all(name in out for name in shipped_robots())


def test_tubes_cli_ik_start_joints_choose_the_nearest_solution(capsys) -> None:  # type: ignore[no-untyped-def]
    """Rotating every actuator by 2π gives the same robot: started there, the IK returns
    the solution 2π away (the one nearest its start), not the one found from α = 0."""
    code, out, err = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.15", "--json")
    assert code == 0, err
    q = np.array(json.loads(out)["robot_joints"])
    start = q.copy()
    start[:3] += 2 * np.pi
    code, out, err = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.15", "--json",
                          "--start-joints-rad-m", ",".join(repr(float(v)) for v in start))
    assert code == 0, err
    d = json.loads(out)
    assert d["reached"] and d["tip_error_m"] < 1e-6
    np.testing.assert_allclose(d["robot_joints"], start, atol=1e-6)
    code, _, err = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.15",
                        "--start-joints", "0,0,0,0.01,-0.1")
    assert code == 1 and "beta_1" in err
