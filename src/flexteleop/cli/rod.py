"""``flexteleop rod``: static Cosserat rod under a tip load (paper Sec. IV-C)."""

from __future__ import annotations

import math

import click
import numpy as np

from flexteleop.cli._common import emit_json, parse_vector
from flexteleop.cli._options import option
from flexteleop.errors import ParameterError


@click.command()
@option("--length-m", "length", aliases=("--length",), type=float, required=True,
        help="Rod length L, m.")
@option("--stiffness-Nm2", "stiffness", aliases=("--stiffness",), required=True,
        metavar="KX,KY,KZ", help="Diagonal stiffness [bend x, bend y, torsion], N·m² (eq. 14).")
@option("--precurvature-per-m", "precurvature", aliases=("--precurvature",), default="0,0,0",
        show_default=True, metavar="UX,UY,UZ",
        help="Constant body-frame precurvature û, 1/m (eq. 17).")
@option("--tip-force-N", "tip_force", aliases=("--tip-force",), required=True,
        metavar="FX,FY,FZ", help="Force the environment applies to the tip, base frame, N.")
@option("--tip-moment-Nm", "tip_moment", aliases=("--tip-moment",), default=None,
        metavar="MX,MY,MZ", help="Moment applied to the tip, base frame, N·m.")
@click.option("--nodes", type=int, default=100, show_default=True, help="Number of nodes (>= 2).")
@click.option("--method", type=click.Choice(["exact", "one-pass"]), default="exact",
              show_default=True, help="Exact (Newton on the tip frame) or the paper's one pass.")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON.")
def rod(
    length: float,
    stiffness: str,
    precurvature: str,
    tip_force: str,
    tip_moment: str | None,
    nodes: int,
    method: str,
    as_json: bool,
) -> None:
    """Solve a rod clamped at the origin (base frame = identity, e3 along z).

    All quantities SI. Prints the tip position and frame; --json adds convergence data.
    The exact method returns the equilibrium on the branch of the unloaded shape (load
    continuation) with a stability verdict; "status" is converged, approximate (the one
    pass), unstable or not_unique (a warning goes to stderr for all but converged).
    """
    from flexteleop.mechanics.rod import Rod, solve_rod
    from flexteleop.mechanics.rod._rod import MAX_NODES

    K = parse_vector("--stiffness-Nm2", stiffness, 3)
    if np.any(K <= 0.0):
        raise ParameterError("--stiffness-Nm2", f"all entries must be > 0 N·m², got {stiffness!r}")
    if not math.isfinite(length) or length <= 0.0:
        raise ParameterError("--length-m", f"must be a finite length > 0 m, got {length}")
    if not 2 <= nodes <= MAX_NODES:
        raise ParameterError("--nodes", f"must be between 2 and {MAX_NODES}, got {nodes}")
    u = parse_vector("--precurvature-per-m", precurvature, 3)
    F = parse_vector("--tip-force-N", tip_force, 3)
    M = None if tip_moment is None else parse_vector("--tip-moment-Nm", tip_moment, 3)
    the_rod = Rod(length, K, u, nodes)
    sol = solve_rod(the_rod, F, tip_moment=M, method="exact" if method == "exact" else "one_pass")
    if sol.status != "converged":
        # not an error (the result is what was asked for), but never silent
        click.echo(f"warning: rod solution is {sol.status}: {sol.message}", err=True)
    if as_json:
        emit_json({
            "tip_position_m": sol.tip_position_m.tolist(),
            "tip_rotation": sol.tip_rotation.tolist(),
            "base_force_N": sol.internal_force_N[0].tolist(),
            "base_moment_N_m": sol.internal_moment_Nm[0].tolist(),
            "method": sol.method,
            "status": sol.status,
            "converged": bool(sol.converged),
            "stable": sol.stable,
            "stability_index": sol.stability_index,
            "iterations": int(sol.iterations),
            "residual_rad": float(sol.residual_rad),
            "n_integrations": int(sol.n_integrations),
            "n_continuation_steps": int(sol.n_continuation_steps),
            "n_rejected_steps": int(sol.n_rejected_steps),
            "n_nodes": int(nodes),
            "message": sol.message,
        })
        return
    p = sol.tip_position_m
    click.echo(f"tip position [m]: {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}")
    click.echo("tip rotation (rows):")
    for row in sol.tip_rotation:
        click.echo("  " + " ".join(f"{x: .9f}" for x in row))
    click.echo(f"{sol.method} ({sol.status}): {sol.message}")
