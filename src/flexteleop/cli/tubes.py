"""``flexteleop tubes``: the N-tube torsional concentric tube model (docs/tubes.md).

ROBOT is a robot TOML file or the name of a shipped robot (``flexteleop tubes list``).
Joints are the robot's own: ``--joints`` takes the N actuator rotations α_i (rad, about
the base z axis, innermost first) followed by one translation per translation group
(m, β <= 0), in the order of the robot's joint names (``alpha_1, .., beta_2_3``). The
per-tube form ``--rotations-rad a1,..,aN --translations-m b1,..,bN`` stays available.
Loads are in the base frame.

``solve --out DIR`` writes the backbone: ``tubes_solve_<robot>_tube<i>.csv`` per tube (the
nodes where the tube is present), ``tubes_solve_<robot>.npz`` (every array) and
``tubes_solve_<robot>.json`` (summary and provenance, describing the other files:
docs/outputs.md), as one group (flexteleop.files.FileSet); the folder is checked before the solve.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from ..errors import ConvergenceError, ParameterError
from ..robots import robot_file_text, shipped_robots
from ._common import check_out, cli_provenance, emit_json, is_quiet, parse_vector
from ._options import option

if TYPE_CHECKING:
    import numpy as np

    from ..mechanics.tubes.torsional import TubeRobot
    from ..mechanics.tubes.torsional.solver import TubeSolution

_SHIPPED = ", ".join(shipped_robots())

#: Rows of the 6-row Jacobian and compliance: tip position, then tip rotation vector.
TIP_ROWS = ("p_x_m", "p_y_m", "p_z_m", "phi_x_rad", "phi_y_rad", "phi_z_rad")
#: Columns of the compliance: tip force, then tip moment (base frame).
LOAD_COLUMNS = ("f_x_N", "f_y_N", "f_z_N", "m_x_Nm", "m_y_Nm", "m_z_Nm")


def _robot(path: str) -> tuple[TubeRobot, dict[str, str]]:
    """The robot and its file ``{"source", "toml"}`` (for the provenance)."""
    # Imported here: keeps `flexteleop --help` free of numpy and numba.
    from ..mechanics.tubes.torsional import TubeRobot
    from ..mechanics.tubes.torsional.robot import read_robot_file

    source, text = read_robot_file(path)
    return TubeRobot.from_toml_text(text, source), {"source": source, "toml": text}


def _per_tube_joints(r: TubeRobot, joints: str | None, rotations: str | None,
                     translations: str | None, option: str = "--joints-rad-m"
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Per-tube (α, β) from the robot's joints or from the per-tube options."""
    n = r.n_tubes
    if joints is not None:
        if rotations is not None or translations is not None:
            raise ParameterError(option, "give either the robot's joints or "
                                 "--rotations-rad/--translations-m, not both")
        q = parse_vector(option, joints, r.n_joints)
        return q[:n], r.tube_translations(q[n:])
    if rotations is None or translations is None:
        raise ParameterError(option, f"give the robot's {r.n_joints} joints "
                             f"({', '.join(r.joint_names)}; rad then m), or both "
                             "--rotations-rad and --translations-m (per tube)")
    return (parse_vector("--rotations-rad", rotations, n),
            parse_vector("--translations-m", translations, n))


def _robot_joints(r: TubeRobot, alpha: np.ndarray, beta: np.ndarray) -> list[float]:
    """The robot's J joints from per-tube (α, β) (a group's first tube gives its β)."""
    return [*map(float, alpha), *(float(beta[g[0]]) for g in r.translation_groups)]


@click.group(help=("N-tube concentric tube robot with torsion (Rucker et al. 2010), SI "
                   f"units. ROBOT is a robot TOML file or a shipped robot: {_SHIPPED}."))
def tubes() -> None:
    pass


@tubes.command("list", short_help="The shipped robots: joints and sources.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def list_robots(as_json: bool) -> None:
    """List the shipped robots with their joints and the source named in each file."""
    from ..mechanics.tubes.torsional import TubeRobot

    rows: list[dict[str, Any]] = []
    for name in shipped_robots():
        r = TubeRobot.from_toml(name)
        first = robot_file_text(name).lstrip().splitlines()[0].lstrip("# ").strip()
        rows.append({"name": name, "n_tubes": r.n_tubes, "joint_names": r.joint_names,
                     "source": first})
    if as_json:
        emit_json({"robots": rows})
        return
    for row in rows:
        click.echo(f"{row['name']}: {row['n_tubes']} tubes, joints "
                   f"{', '.join(row['joint_names'])}")
        click.echo(f"    {row['source']}")


@tubes.command("solve", short_help="Loaded equilibrium: tip pose, Jacobian, stability.")
@click.argument("robot")
@option("--joints-rad-m", "joints", aliases=("--joints",), metavar="A1,..,AN,B1,..",
        default=None,
              help="The robot's joints: N rotations (rad) then one translation per group "
                   "(m, <= 0), in joint-name order (see `tubes list`).")
@click.option("--rotations-rad", metavar="A1,..,AN", default=None,
              help="Per-tube form: actuator rotations α_i, rad (innermost first).")
@click.option("--translations-m", metavar="B1,..,BN", default=None,
              help="Per-tube form: actuator translations β_i <= 0, m (innermost first).")
@click.option("--tip-force-N", "tip_force", metavar="FX,FY,FZ", default=None,
              help="Force on the innermost tube's tip, N, base frame.")
@click.option("--tip-moment-Nm", "tip_moment", metavar="MX,MY,MZ", default=None,
              help="Moment on the innermost tube's tip, N·m, base frame.")
@click.option("--out", "out", type=click.Path(path_type=Path), default=None,
              help="Folder for the backbone: tubes_solve_<robot>_tube<i>.csv, "
                   "tubes_solve_<robot>.npz and tubes_solve_<robot>.json.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def solve(robot: str, joints: str | None, rotations_rad: str | None,
          translations_m: str | None, tip_force: str | None, tip_moment: str | None,
          out: Path | None, as_json: bool) -> None:
    """Solve the loaded equilibrium; exit 1 if there is no stable one."""
    check_out(out)
    r, robot_file = _robot(robot)
    a, b = _per_tube_joints(r, joints, rotations_rad, translations_m)
    F = None if tip_force is None else parse_vector("--tip-force-N", tip_force, 3)
    M = None if tip_moment is None else parse_vector("--tip-moment-Nm", tip_moment, 3)
    try:
        sol = r.solve(a, b, F, M)
    except ConvergenceError as exc:
        raise ConvergenceError(f"no equilibrium found for this load: {exc}") from None
    if not sol.stable:
        raise ConvergenceError(
            "the only equilibrium found is unstable (a conjugate point: the robot would "
            f"snap); tip would be at {sol.tip_position_m.round(9).tolist()} m")
    n = r.n_tubes
    summary = {
        "robot": r.name,
        # per-tube joint names: the columns of "jacobian" (kept as before)
        "joint_names": [f"alpha_{i + 1}" for i in range(n)] + [f"beta_{i + 1}" for i in range(n)],
        "robot_joint_names": r.joint_names,
        "robot_joints": _robot_joints(r, a, b),
        "rotations_rad": a.tolist(),
        "translations_m": b.tolist(),
        "tip_position_m": sol.tip_position_m.tolist(),
        "tip_rotation": sol.tip_rotation.tolist(),
        "converged": bool(sol.converged),
        "stable": bool(sol.stable),
        "stability_margin": float(sol.stability_margin),
        "jacobian_rows": list(TIP_ROWS),
        "joint_jacobian": sol.joint_jacobian.tolist(),
        "compliance": sol.compliance.tolist(),
        "compliance_columns": list(LOAD_COLUMNS),
        "jacobian": sol.jacobian.tolist(),
    }
    if out is not None:
        files = _write_backbone(out, robot, r, sol, summary, robot_file)
        if not is_quiet() and not as_json:
            click.echo(f"wrote {', '.join(p.name for p in files)} to {out}", err=True)
    if as_json:
        emit_json({**summary, "backbone_m": sol.positions_m.tolist()})
        return
    x, y, z = sol.tip_position_m
    click.echo(f"tip position = [{x:.9g}, {y:.9g}, {z:.9g}] m")
    click.echo("tip rotation = " + "; ".join(
        "[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in sol.tip_rotation))
    click.echo(f"converged = {sol.converged}, stable = {sol.stable}, "
               f"{len(sol.s_m)} backbone nodes (use --json for them, the Jacobian and "
               "compliance)")


def backbone_columns(sol: TubeSolution, tube: int) -> dict[str, np.ndarray]:
    """The CSV columns of tube ``tube`` (0-based) at the nodes where it is present.

    Arc length, backbone position, the tube's twist angle and torsion, and the internal
    force and moment of the whole backbone there (base frame), units in the names.
    """
    k = sol.tube_present[:, tube]
    cols: dict[str, np.ndarray] = {"s_m": sol.s_m[k]}
    for j, ax in enumerate("xyz"):
        cols[f"{ax}_m"] = sol.positions_m[k, j]
    cols["theta_rad"] = sol.tube_angles_rad[k, tube]
    cols["torsion_rad_per_m"] = sol.tube_torsions_rad_per_m[k, tube]
    for j, ax in enumerate("xyz"):
        cols[f"n_{ax}_N"] = sol.internal_force_N[k, j]
    for j, ax in enumerate("xyz"):
        cols[f"m_{ax}_Nm"] = sol.internal_moment_Nm[k, j]
    return cols


def _write_backbone(out: Path, robot: str, r: TubeRobot, sol: TubeSolution,
                    summary: dict[str, Any],
                    robot_file: dict[str, str]) -> list[Path]:
    from ..files import FileSet, csv_text, dumps_json, npz_bytes

    # named after the command and the robot file (docs/outputs.md, "Names")
    stem = f"tubes_solve_{Path(robot).name.removesuffix('.toml')}"
    csvs = [out / f"{stem}_tube{i + 1}.csv" for i in range(r.n_tubes)]
    npz, js = out / f"{stem}.npz", out / f"{stem}.json"
    prov = cli_provenance(scenario=robot_file, files=[p.name for p in (*csvs, npz, js)])
    arrays = {"s_m": sol.s_m, "positions_m": sol.positions_m, "rotations_1": sol.rotations,
              "tube_angles_rad": sol.tube_angles_rad,
              "tube_torsions_rad_per_m": sol.tube_torsions_rad_per_m,
              "tube_present_bool": sol.tube_present, "curvature_per_m": sol.curvature_per_m,
              "internal_force_N": sol.internal_force_N,
              "internal_moment_Nm": sol.internal_moment_Nm,
              "tip_position_m": sol.tip_position_m, "tip_rotation_1": sol.tip_rotation}
    files = FileSet()
    for i, path in enumerate(csvs):
        files.add_text(path, csv_text(backbone_columns(sol, i)))
    files.add_bytes(npz, npz_bytes(arrays, prov))
    files.add_text(js, dumps_json({**summary, "provenance": prov}))
    return files.commit()


@tubes.command("ik", short_help="Joints that put the loaded tip at a target.")
@click.argument("robot")
@click.option("--tip-m", "tip", metavar="X,Y,Z", required=True, help="Target tip position, m.")
@click.option("--tip-force-N", "tip_force", metavar="FX,FY,FZ", default=None,
              help="Force on the tip, N, base frame.")
@option("--start-joints-rad-m", "start_joints", aliases=("--start-joints",),
        metavar="A1,..,AN,B1,..", default=None,
              help="Start the iteration at these robot joints (rad, then m per group): "
                   "the solution found is the one nearest this start.")
@click.option("--tol-m", type=float, default=1e-6, show_default=True,
              help="Position tolerance, m.")
@click.option("--nearest", is_flag=True,
              help="If unreachable, report the nearest point found instead of failing.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def ik(robot: str, tip: str, tip_force: str | None, start_joints: str | None, tol_m: float,
       nearest: bool, as_json: bool) -> None:
    """Damped least-squares IK on the loaded model (exit 1 if out of reach)."""
    from ..mechanics.tubes.torsional.ik import inverse_kinematics_tubes

    r, _ = _robot(robot)
    target = parse_vector("--tip-m", tip, 3)
    F = None if tip_force is None else parse_vector("--tip-force-N", tip_force, 3)
    start: dict[str, Any] = {}
    if start_joints is not None:
        a0, b0 = _per_tube_joints(r, start_joints, None, None, "--start-joints-rad-m")
        r.check_joints(a0, b0)   # a start outside the limits is named, not projected
        start = {"initial_rotations_rad": a0, "initial_translations_m": b0}
    res = inverse_kinematics_tubes(r, target, tip_force_N=F, tol=tol_m, nearest=nearest,
                                   **start)
    out = {
        "rotations_rad": res.rotations_rad.tolist(),
        "translations_m": res.translations_m.tolist(),
        "robot_joint_names": r.joint_names,
        "robot_joints": _robot_joints(r, res.rotations_rad, res.translations_m),
        "tip_position_m": res.tip_position_m.tolist(),
        "tip_error_m": float(res.tip_error_m),
        "reached": bool(res.reached),
        "stable": bool(res.stable),
    }
    if as_json:
        emit_json(out)
        return
    if not res.reached:
        click.echo(f"target out of reach; nearest point found is {res.tip_error_m:.3g} m away")
    click.echo("joints (" + ", ".join(r.joint_names) + ") = "
               + ", ".join(f"{v:.9g}" for v in out["robot_joints"]))
    click.echo("rotations_rad  = " + ", ".join(f"{v:.9g}" for v in res.rotations_rad))
    click.echo("translations_m = " + ", ".join(f"{v:.9g}" for v in res.translations_m))
    click.echo(f"tip error = {res.tip_error_m:.3g} m, stable = {res.stable}")
