"""Robot TOML format, shipped robots and the ``flexteleop tubes`` CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexteleop.errors import ScenarioError, UnknownNameError
from flexteleop.mechanics.tubes.torsional import TubeRobot, shipped_robots
from tests.cli.test_tubes_cli import run_tubes_cli

TUBE = """
[[tube]]
outer_radius_m = 0.000762
inner_radius_m = 0.00065
length_m = 0.163
precurved_length_m = 0.05
precurvature_per_m = [10.0, 0.0]   # (ux, uy), tube's material frame
youngs_modulus_Pa = 58e9
poisson_ratio = 0.3
"""


def test_tubes_issue_example_parses_and_extra_keys_are_refused() -> None:
    # robot files are as strict as scenario files (issue 17): an unknown key is an error
    with pytest.raises(ScenarioError, match=r"x\.toml: tube\[1\]\.colour: unknown key"):
        TubeRobot.from_toml_text(TUBE + "colour = 'blue'\n", "x.toml")
    r = TubeRobot.from_toml_text(TUBE, "x.toml")
    t = r.tubes[0]
    assert r.n_tubes == 1 and r.n_joints == 2
    assert t.bending_stiffness == pytest.approx(58e9 * np.pi * (0.000762**4 - 0.00065**4) / 4)
    assert t.torsional_stiffness == pytest.approx(t.bending_stiffness / 1.3)
    assert t.sections[0].precurvature_per_m == (10.0, 0.0)


@pytest.mark.parametrize(("edit", "key"), [
    (("outer_radius_m = 0.000762", ""), "tube[1].outer_radius_m: missing"),
    (("length_m = 0.163", "length_m = 'long'"), "tube[1].length_m: must be a number"),
    (("[10.0, 0.0]", "[10.0]"), "tube[1].precurvature_per_m"),
    (("poisson_ratio = 0.3", "poisson_ratio = 0.7"), "poisson_ratio"),
    (("precurved_length_m = 0.05", "precurved_length_m = 0.5"), "sections"),
    (("[[tube]]", "[[tube]"), "not valid TOML"),
])
def test_tubes_malformed_robot_file_names_the_key(edit: tuple[str, str], key: str) -> None:
    with pytest.raises(ScenarioError, match=key.replace("[", r"\[").replace("]", r"\]")):
        TubeRobot.from_toml_text(TUBE.replace(*edit), "bad.toml")


def test_tubes_shipped_robots_load_and_solve() -> None:
    assert {"fig5", "three_tube"} <= set(shipped_robots())
    fig5 = TubeRobot.from_toml("fig5")
    assert fig5.n_tubes == 3 and fig5.n_joints == 5
    assert fig5.joint_names == ["alpha_1", "alpha_2", "alpha_3", "beta_1", "beta_2_3"]
    b = fig5.tube_translations([-0.15, -0.12])
    sol = fig5.solve([0.0, 0.5, 3.0], b, [0.0, 0.05, 0.0])
    assert sol.converged and sol.stable
    assert sol.joint_jacobian.shape == (6, 5)
    # the grouped translation column differentiates along the group's motion: tubes 2 and
    # 3 end together, so it is NOT the sum of the members' (one-sided) columns; central
    # differences of full solves moving both
    e = 1e-6
    tips = [fig5.solve([0.0, 0.5, 3.0], fig5.tube_translations([-0.15, -0.12 + d]),
                       [0.0, 0.05, 0.0]).tip_position_m for d in (e, -e)]
    ref = (tips[0] - tips[1]) / (2 * e)
    np.testing.assert_allclose(sol.joint_jacobian[:3, 4], ref, atol=2e-6 * np.abs(ref).max())
    three = TubeRobot.from_toml("three_tube")
    assert three.n_joints == 6
    with pytest.raises(UnknownNameError):
        TubeRobot.from_toml("no_such_robot")


def test_tubes_robot_from_file(tmp_path: Path) -> None:
    p = tmp_path / "r.toml"
    p.write_text(TUBE, encoding="utf-8")
    assert TubeRobot.from_toml(p).n_tubes == 1
    with pytest.raises(ScenarioError, match="cannot read"):
        TubeRobot.from_toml(tmp_path / "missing.toml")


def test_tubes_cli_solve_json_matches_library(capsys) -> None:  # type: ignore[no-untyped-def]
    code, out, err = run_tubes_cli(capsys, "solve", "fig5", "--rotations-rad", "0,0.5,3",
                          "--translations-m", "-0.15,-0.12,-0.12", "--tip-force-N", "0,0.05,0",
                          "--json")
    assert code == 0, err
    d = json.loads(out)
    sol = TubeRobot.from_toml("fig5").solve([0, 0.5, 3], [-0.15, -0.12, -0.12], [0, 0.05, 0])
    np.testing.assert_allclose(d["tip_position_m"], sol.tip_position_m, atol=1e-15)
    assert np.array(d["jacobian"]).shape == (6, 6)
    assert np.array(d["compliance"]).shape == (6, 6)
    assert np.array(d["tip_rotation"]).shape == (3, 3)
    assert d["stable"] and d["converged"]
    assert np.array(d["backbone_m"]).shape[1] == 3


@pytest.mark.parametrize(("args", "msg"), [
    (("--rotations-rad", "0,0,0", "--translations-m", "0.01,-0.12,-0.12"), "beta_1"),
    (("--rotations-rad", "0,0", "--translations-m", "-0.15,-0.12,-0.12"), "--rotations-rad"),
    (("--rotations-rad", "0,0,0", "--translations-m", "-0.15,-0.12,-0.12",
      "--tip-force-N", "1e6,0,0"), "no equilibrium"),
])
def test_tubes_cli_errors(capsys, args, msg) -> None:  # type: ignore[no-untyped-def]
    code, _, err = run_tubes_cli(capsys, "solve", "fig5", *args)
    assert code == 1
    assert err.startswith("error:") and msg in err


def test_tubes_cli_unstable_load_is_an_error(capsys) -> None:  # type: ignore[no-untyped-def]
    """A straight tube pushed axially beyond Euler's load has no stable equilibrium."""
    toml = TUBE.replace("precurved_length_m = 0.05", "precurved_length_m = 0.0")
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "straight.toml"
        p.write_text(toml, encoding="utf-8")
        from flexteleop.mechanics.tubes.torsional import Tube

        t = TubeRobot.from_toml(p).tubes[0]
        pc = np.pi**2 * t.bending_stiffness / (4 * 0.163**2)
        code, _, err = run_tubes_cli(capsys, "solve", str(p), "--rotations-rad", "0",
                            "--translations-m", "0", "--tip-force-N", f"0,0,{-1.2 * pc}")
        assert isinstance(t, Tube)
    assert code == 1 and "unstable" in err


def test_tubes_cli_ik(capsys) -> None:  # type: ignore[no-untyped-def]
    code, out, err = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.15", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["tip_error_m"] < 1e-6 and d["stable"]
    sol = TubeRobot.from_toml("fig5").solve(d["rotations_rad"], d["translations_m"])
    assert np.linalg.norm(sol.tip_position_m - [0.02, 0.01, 0.15]) < 1e-6
    code, _, err = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.5")
    assert code == 1 and "nearest point" in err
    code, out, _ = run_tubes_cli(capsys, "ik", "fig5", "--tip-m", "0.02,0.01,0.5", "--nearest",
                                 "--json")
    assert code == 0 and not json.loads(out)["reached"]


def test_tubes_ik_under_load_round_trips() -> None:
    from flexteleop.mechanics.tubes.torsional.ik import inverse_kinematics_tubes

    robot = TubeRobot.from_toml("fig5")
    F = [0.0, 0.03, -0.02]
    target = [0.015, -0.01, 0.16]
    res = inverse_kinematics_tubes(robot, target, tip_force_N=F, tol=1e-7)
    assert res.reached and res.tip_error_m <= 1e-7
    robot.check_joints(res.rotations_rad, res.translations_m)  # inside the limits
    sol = robot.solve(res.rotations_rad, res.translations_m, F)
    assert np.linalg.norm(sol.tip_position_m - target) <= 1e-7


@pytest.mark.parametrize("bad", [2.5, -1, "3", True])
def test_tubes_max_iter_must_be_a_nonnegative_integer(bad: object) -> None:
    from flexteleop.errors import ParameterError
    from flexteleop.mechanics.tubes.torsional import solve_tubes

    r = TubeRobot.from_toml_text(TUBE, "x.toml")
    with pytest.raises(ParameterError, match="max_iter"):
        r.solver(max_iter=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="max_iter"):
        solve_tubes(r, [0.0], [-0.05], max_iter=bad)  # type: ignore[arg-type]
    from flexteleop.mechanics.tubes.torsional.ik import inverse_kinematics_tubes

    with pytest.raises(ParameterError, match="max_iter"):
        inverse_kinematics_tubes(r, [0.0, 0.0, 0.1], max_iter=bad)  # type: ignore[arg-type]


def test_tubes_robot_file_errors_use_the_files_1_based_tube_numbers() -> None:
    same = TUBE + TUBE  # tube 2 has the same radii as tube 1: it does not fit around it
    with pytest.raises(ScenarioError, match=r"tube\[2\]\.inner_radius_m.*tube\[1\]\.outer"):
        TubeRobot.from_toml_text(same, "x.toml")
    with pytest.raises(ScenarioError, match=r"numbers 1\.\.1 \(1-based\), got \[\[0\]\]"):
        TubeRobot.from_toml_text("translation_groups = [[0]]\n" + TUBE, "x.toml")


def test_tubes_dataclasses_replace_leaves_the_original_robot_alone() -> None:
    import dataclasses

    r = TubeRobot.from_toml("three_tube")
    beta = [-0.05, -0.04, -0.03]
    before = r.solve([0.0, 0.0, 0.0], beta).tip_position_m
    t0 = r.tubes[0]
    stiffer = dataclasses.replace(t0, youngs_modulus_Pa=10.0 * t0.youngs_modulus_Pa)
    r2 = dataclasses.replace(r, tubes=(stiffer, *r.tubes[1:]))
    assert r2.packed.bending_stiffness_Nm2[0] == pytest.approx(stiffer.bending_stiffness)
    assert r.packed.bending_stiffness_Nm2[0] == pytest.approx(t0.bending_stiffness)
    np.testing.assert_array_equal(r.solve([0.0, 0.0, 0.0], beta).tip_position_m, before)


def test_tubes_absurdly_small_step_is_refused_not_run() -> None:
    from flexteleop.errors import ParameterError

    r = TubeRobot.from_toml_text(TUBE.replace("[[tube]]", "solver = { max_step_m = 1e-10 }\n"
                                              "[[tube]]"), "x.toml")
    assert r.max_step_m == 1e-10
    with pytest.raises(ParameterError, match="max_step_m"):
        r.solve([0.0], [-0.05])
    with pytest.raises(ParameterError, match="max_step_m"):
        r.solver()


@pytest.mark.parametrize("tol", [float("nan"), -1e-3])
def test_tubes_check_joints_tolerance_is_checked(tol: float) -> None:
    from flexteleop.errors import ParameterError

    r = TubeRobot.from_toml_text(TUBE, "x.toml")
    with pytest.raises(ParameterError, match="tol"):
        r.check_joints([0.0], [0.5], tol=tol)  # beta > 0: NaN let it through
