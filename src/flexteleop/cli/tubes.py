"""``flexteleop tubes``: the N-tube torsional concentric tube model (docs/tubes.md).

ROBOT is a robot TOML file or the name of a shipped robot (``fig5``, ``three_tube``).
Joint values are per tube, innermost first: ``--rotations-rad a1,..,aN`` (rad, about the
base z axis, applied at the actuators) and ``--translations-m b1,..,bN`` (m, β_i <= 0).
Loads are in the base frame.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import click

from ..errors import ConvergenceError
from ._common import emit_json, parse_vector

if TYPE_CHECKING:
    from ..mechanics.tubes.torsional import TubeRobot


def _robot(path: str) -> TubeRobot:
    # Imported here: keeps `flexteleop --help` free of numba.
    from ..mechanics.tubes.torsional import TubeRobot

    return TubeRobot.from_toml(path)


@click.group()
def tubes() -> None:
    """N-tube concentric tube robot with torsion (Rucker et al. 2010), SI units."""


@tubes.command("solve", short_help="Loaded equilibrium: tip pose, Jacobian, stability.")
@click.argument("robot")
@click.option("--rotations-rad", metavar="A1,..,AN", required=True,
              help="Actuator rotations α_i, rad (innermost first).")
@click.option("--translations-m", metavar="B1,..,BN", required=True,
              help="Actuator translations β_i <= 0, m (innermost first).")
@click.option("--tip-force-N", "tip_force", metavar="FX,FY,FZ", default=None,
              help="Force on the innermost tube's tip, N, base frame.")
@click.option("--tip-moment-Nm", "tip_moment", metavar="MX,MY,MZ", default=None,
              help="Moment on the innermost tube's tip, N·m, base frame.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def solve(robot, rotations_rad, translations_m, tip_force, tip_moment, as_json) -> None:
    """Solve the loaded equilibrium; exit 1 if there is no stable one."""
    r = _robot(robot)
    n = r.n_tubes
    a = parse_vector("--rotations-rad", rotations_rad, n)
    b = parse_vector("--translations-m", translations_m, n)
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
    out = {
        "robot": r.name,
        "joint_names": [f"alpha_{i + 1}" for i in range(n)] + [f"beta_{i + 1}" for i in range(n)],
        "tip_position_m": sol.tip_position_m.tolist(),
        "tip_rotation": sol.tip_rotation.tolist(),
        "converged": bool(sol.converged),
        "stable": bool(sol.stable),
        "jacobian": sol.jacobian.tolist(),
        "compliance": sol.compliance.tolist(),
        "backbone_m": sol.positions.tolist(),
    }
    if as_json:
        emit_json(out)
        return
    x, y, z = sol.tip_position_m
    click.echo(f"tip position = [{x:.9g}, {y:.9g}, {z:.9g}] m")
    click.echo("tip rotation = " + "; ".join(
        "[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in sol.tip_rotation))
    click.echo(f"converged = {sol.converged}, stable = {sol.stable}, "
               f"{len(sol.s)} backbone nodes (use --json for them, the Jacobian and compliance)")


@tubes.command("ik", short_help="Joints that put the loaded tip at a target.")
@click.argument("robot")
@click.option("--tip-m", "tip", metavar="X,Y,Z", required=True, help="Target tip position, m.")
@click.option("--tip-force-N", "tip_force", metavar="FX,FY,FZ", default=None,
              help="Force on the tip, N, base frame.")
@click.option("--tol-m", type=float, default=1e-6, show_default=True,
              help="Position tolerance, m.")
@click.option("--nearest", is_flag=True,
              help="If unreachable, report the nearest point found instead of failing.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON.")
def ik(robot, tip, tip_force, tol_m, nearest, as_json) -> None:
    """Damped least-squares IK on the loaded model (exit 1 if out of reach)."""
    from ..mechanics.tubes.torsional.ik import inverse_kinematics_tubes

    r = _robot(robot)
    target = parse_vector("--tip-m", tip, 3)
    F = None if tip_force is None else parse_vector("--tip-force-N", tip_force, 3)
    res = inverse_kinematics_tubes(r, target, tip_force_N=F, tol=tol_m, nearest=nearest)
    out = {
        "rotations_rad": res.rotations_rad.tolist(),
        "translations_m": res.translations_m.tolist(),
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
    click.echo("rotations_rad  = " + ", ".join(f"{v:.9g}" for v in res.rotations_rad))
    click.echo("translations_m = " + ", ".join(f"{v:.9g}" for v in res.translations_m))
    click.echo(f"tip error = {res.tip_error_m:.3g} m, stable = {res.stable}")


