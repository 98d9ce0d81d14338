"""Robot files are as strict as scenario files, and the published tube sets we ship.

A typo in a robot file used to be silently ignored: ``[[tube.sectoin]]`` made a curved
tube straight, ``poison_ratio = 0.45`` used 0.3 and ``translaton_groups`` gave six joints
instead of five (issue 17). Each is now one error naming the file, the table and the key,
with the nearest valid name.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from flexteleop.cli.main import main
from flexteleop.errors import ScenarioError
from flexteleop.mechanics.tubes.torsional import TubeRobot, shipped_robots
from flexteleop.mechanics.tubes.torsional.robot import ROBOT_KEYS

CURVED = """
name = "typo"
translation_groups = [[1], [2]]

[[tube]]
outer_radius_m = 0.000381
inner_radius_m = 0.000305
length_m = 0.300
youngs_modulus_Pa = 58e9
poisson_ratio = 0.3

[[tube.section]]
length_m = 0.035
precurvature_per_m = [0.0, 20.0]

[[tube]]
outer_radius_m = 0.000635
inner_radius_m = 0.000520
length_m = 0.200
youngs_modulus_Pa = 58e9

[solver]
max_step_m = 0.002
"""


@pytest.mark.parametrize(("edit", "where", "nearest"), [
    (("[[tube.section]]", "[[tube.sectoin]]"), "tube[1].sectoin", "section"),
    (("poisson_ratio = 0.3", "poison_ratio = 0.45"), "tube[1].poison_ratio", "poisson_ratio"),
    (("translation_groups", "translaton_groups"), "translaton_groups", "translation_groups"),
    (("[solver]\nmax_step_m", "[solver]\nmax_stp_m"), "solver.max_stp_m", "max_step_m"),
    (("[solver]", "[solvr]"), "solvr", "solver"),
    (("length_m = 0.035", "lenght_m = 0.035"), "tube[1].section[1].lenght_m", "length_m"),
    (("youngs_modulus_Pa = 58e9\n\n[solver]", "young_modulus_Pa = 58e9\n\n[solver]"),
     "tube[2].young_modulus_Pa", "youngs_modulus_Pa"),
])
def test_tubes_robot_file_typo_is_one_error_with_the_nearest_name(
        edit: tuple[str, str], where: str, nearest: str) -> None:
    text = CURVED.replace(*edit)
    assert text != CURVED
    with pytest.raises(ScenarioError) as info:
        TubeRobot.from_toml_text(text, "typo.toml")
    msg = str(info.value)
    assert msg.startswith(f"typo.toml: {where}: unknown ")
    assert msg.endswith(f"did you mean {nearest!r}?")
    assert "\n" not in msg


def test_tubes_robot_file_without_typos_keeps_its_meaning() -> None:
    """The reference file parses to what it says (the typos above would change it)."""
    r = TubeRobot.from_toml_text(CURVED, "typo.toml")
    assert r.n_joints == 4 and r.joint_names[-2:] == ["beta_1", "beta_2"]
    assert r.tubes[0].sections[0].precurvature_per_m == (0.0, 20.0)
    assert r.tubes[0].poisson_ratio == 0.3 and r.max_step_m == 0.002


def test_tubes_robot_keys_are_what_the_shipped_files_use() -> None:
    """Every key of every shipped file is in ROBOT_KEYS (the strict reader reads them)."""
    for name in shipped_robots():
        assert TubeRobot.from_toml(name).n_tubes >= 1
    assert set(ROBOT_KEYS) == {"", "solver", "tube", "tube.section"}


def test_tubes_cli_names_the_typo_in_one_error_line(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    p = tmp_path / "bad.toml"
    p.write_text(CURVED.replace("poisson_ratio", "poison_ratio"), encoding="utf-8")
    with pytest.raises(SystemExit) as info:
        main(["tubes", "solve", str(p), "--joints", "0,0,-0.1,-0.05"])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and err.count("\n") == 1
    assert f"{p}: tube[1].poison_ratio" in err and "'poisson_ratio'" in err


# --- published tube sets -----------------------------------------------------------------

def _I(ro: float, ri: float) -> float:
    return math.pi * (ro**4 - ri**4) / 4.0


def test_tubes_timclab_set_matches_its_parameter_table() -> None:
    """TIMClab-CAMI/Modeling-and-Control-of-Concentric-Tube-Continuum-Robots,
    parameters/parameters.csv (commit bde8da6): E = 58 GPa, ν = 0.3, radii (m)
    in 0.65/0.81/1.03 mm, out 0.762/0.9/1.175 mm, L = 463/330.5/199 mm, curved 50 mm each,
    Ux = 10, 5, 7 1/m."""
    r = TubeRobot.from_toml("timclab_3tube")
    ref = [(0.000762, 0.00065, 0.463, 10.0), (0.0009, 0.00081, 0.3305, 5.0),
           (0.001175, 0.00103, 0.199, 7.0)]
    for t, (ro, ri, L, ux) in zip(r.tubes, ref, strict=True):
        assert (t.outer_radius_m, t.inner_radius_m, t.length_m) == (ro, ri, L)
        assert t.youngs_modulus_Pa == 58e9 and t.poisson_ratio == 0.3
        assert [(s.length_m, s.precurvature_per_m) for s in t.sections] == [(0.05, (ux, 0.0))]
    # the repository's own offsets place the tips at 165, 110 and 54 mm
    beta = [-0.298, -0.2205, -0.145]
    sol = r.solve([0.0, 0.0, 0.0], beta)
    assert sol.converged and sol.stable
    np.testing.assert_allclose(float(sol.s_m[-1]), 0.463 - 0.298, rtol=0, atol=1e-12)
    # aligned, unloaded tubes bend in the y-z plane (Ux rotates about the x axis)
    assert abs(sol.tip_position_m[0]) < 1e-9 and abs(sol.tip_position_m[1]) > 1e-3


def test_tubes_rucker2010_set_matches_its_published_stiffness() -> None:
    """Rucker, Jones & Webster, IEEE T-RO 26(5) 2010, Table I as it appears in public
    code: keshaviyengar/ctr_kinematics scripts/ctr_model.m (b06d852) lists
    I = [0.0601, 0.3267, 0.8432]e-12 m⁴ and J = 2I; RViMLab/IROS2019-CTR-Manipulability
    Example.py (9a4b830) lists the diameters, whose tube 3 (ID 2.0, OD 2.2 mm) gives
    I = 3.645e-13 m⁴, not 8.432e-13: the file uses OD 2.4 mm, which does."""
    r = TubeRobot.from_toml("rucker2010")
    I_pub = [0.0601e-12, 0.3267e-12, 0.8432e-12]
    E_pub = [6.4359738368e10, 5.2548578304e10, 4.7163091968e10]
    G_pub = [2.5091302912e10, 2.1467424256e10, 2.9788923392e10]
    for t, Ip, Ep, Gp in zip(r.tubes, I_pub, E_pub, G_pub, strict=True):
        assert t.second_moment_m4 == pytest.approx(Ip, rel=1e-3)   # published to 4 digits
        assert t.bending_stiffness == pytest.approx(Ep * Ip, rel=1e-3)
        assert t.torsional_stiffness == pytest.approx(Gp * 2 * Ip, rel=1e-3)
    assert _I(1.1e-3, 1.0e-3) == pytest.approx(3.645e-13, rel=1e-3)  # the mismatch
    assert [t.length_m for t in r.tubes] == [0.431, 0.332, 0.174]
    assert [t.sections[0].length_m for t in r.tubes] == [0.103, 0.113, 0.134]
    # the published code's home joints (q_0 = -285.8, -202.5, -94.5 mm)
    sol = r.solve([0.0, 0.0, 0.0], [-0.2858, -0.2025, -0.0945])
    assert sol.converged and sol.stable
    np.testing.assert_allclose(float(sol.s_m[-1]), 0.431 - 0.2858, rtol=0, atol=1e-12)


#: A joint state inside the limits of each shipped robot, per tube (β, m).
HOME_M = {
    "timclab_3tube": [-0.298, -0.2205, -0.145],   # the repository's offsets
    "rucker2010": [-0.2858, -0.2025, -0.0945],    # the published code's q_0
    "fig5": [-0.15, -0.12, -0.12],
    "three_tube": [-0.05, -0.04, -0.03],
}


@pytest.mark.parametrize("name", sorted(HOME_M))
def test_tubes_shipped_robot_solves_loaded_and_names_its_source(name: str) -> None:
    robot = TubeRobot.from_toml(name)
    F = [0.0, 0.01, 0.0]
    sol = robot.solve(np.zeros(robot.n_tubes), HOME_M[name], F)
    assert sol.converged and sol.stable
    # a tip force does positive work on the tip (the compliance is positive along it)
    assert sol.compliance[1, 1] > 0.0
    free = robot.solve(np.zeros(robot.n_tubes), HOME_M[name])
    assert float(np.dot(sol.tip_position_m - free.tip_position_m, F)) > 0.0
    from importlib.resources import files

    text = (files("flexteleop.robots") / f"{name}.toml").read_text(encoding="utf-8")
    assert text.lstrip().startswith("#")   # every shipped file starts with its source


def test_tubes_fig5_says_its_gauges_are_representative() -> None:
    from importlib.resources import files

    text = (files("flexteleop.robots") / "fig5.toml").read_text(encoding="utf-8")
    assert "representative" in text.lower()


def _planar_tip(robot: TubeRobot, beta: list[float]) -> np.ndarray:
    """Tip of aligned tubes with (ux, 0) precurvatures: an independent closed form.

    With every α = 0 the precurvatures lie in one plane, nothing twists, and on each
    interval between tube ends and section boundaries the backbone is a circular arc of
    curvature Σ EI_i κ_i / Σ EI_i over the tubes present (Dupont et al. 2010, eq. 3 with
    θ_i = 0; Webster & Jones 2010). A curvature about +x turns the tangent from +z
    towards −y: t(φ) = (0, −sin φ, cos φ) with φ' = κ.
    """
    tubes = robot.tubes
    ends = [b + t.length_m for b, t in zip(beta, tubes, strict=True)]
    curved = [e - t.sections[0].length_m for e, t in zip(ends, tubes, strict=True)]
    cuts = sorted({0.0, *(c for c in (*ends, *curved) if 0.0 < c < ends[0]), ends[0]})
    p = np.zeros(3)
    phi = 0.0
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        mid = 0.5 * (a + b)
        present = [i for i, e in enumerate(ends) if mid < e]
        ei = np.array([tubes[i].bending_stiffness for i in present])
        k = np.array([tubes[i].sections[0].precurvature_per_m[0] if mid > curved[i] else 0.0
                      for i in present])
        kappa = float(ei @ k / ei.sum())
        ds = b - a
        if kappa == 0.0:
            p += ds * np.array([0.0, -math.sin(phi), math.cos(phi)])
        else:
            phi1 = phi + kappa * ds
            p += np.array([0.0, (math.cos(phi1) - math.cos(phi)) / kappa,
                           (math.sin(phi1) - math.sin(phi)) / kappa])
            phi = phi1
    return p


@pytest.mark.parametrize("name", ["timclab_3tube", "rucker2010"])
def test_tubes_published_sets_unloaded_and_aligned_match_the_planar_closed_form(
        name: str) -> None:
    robot = TubeRobot.from_toml(name)
    sol = robot.solve([0.0, 0.0, 0.0], HOME_M[name])
    np.testing.assert_allclose(sol.tip_position_m, _planar_tip(robot, HOME_M[name]),
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(sol.tube_torsions_rad_per_m, 0.0, atol=1e-9)


def test_tubes_robot_and_scenario_files_share_one_typo_check() -> None:
    """The robot reader is the scenario reader (one mechanism): a scenario-file typo gets
    the same nearest-name hint."""
    from flexteleop.scenarios import ScenarioReader

    rd = ScenarioReader("s.toml", {})
    with pytest.raises(ScenarioError) as info:
        rd.table("environment", {"kee": 5.0}, ("type", "ke", "be"))
    assert str(info.value) == ("s.toml: [environment] kee: unknown key (known: type, ke, be)"
                               "; did you mean 'ke'?")
    with pytest.raises(ScenarioError, match=r"unknown section \[operatr\].*'operator'\?$"):
        ScenarioReader("s.toml", {"operatr": {}}).check_sections(("scenario", "operator"), ())
