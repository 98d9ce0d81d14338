"""``flexteleop ctr``: forward and inverse kinematics of a concentric tube pair.

Tube 1 is the inner tube, tube 2 the outer; pairs of values are given as ``V1,V2``.
Precurvature is about each tube's own +y axis, 1/m. Defaults (see
``docs/ctr-kinematics.md``): torsional stiffness ``GJ = EI / (1 + ν)`` with the NiTi-like
ν = 0.3; tube length 1 m (generous, so that it does not limit the extension unless
``--tube-length-m`` or ``--length-max-m`` is given).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import click
import numpy as np

from flexteleop._validation import check_nonnegative, check_positive
from flexteleop.cli._common import emit_json, parse_vector
from flexteleop.cli._options import json_option, option
from flexteleop.errors import ParameterError, UnreachableTargetError

if TYPE_CHECKING:
    from flexteleop.mechanics.tubes.pair import TubePair

DEFAULT_TUBE_LENGTH_M = 1.0


def _pair(
    bending: str,
    precurvature: str,
    torsional: str | None,
    tube_length: float | None,
    length_min: float = 0.0,
    length_max: float | None = None,
) -> TubePair:
    # Imported here, not at module level: keeps `flexteleop --help` free of numba.
    from flexteleop.mechanics.tubes.pair import NITI_POISSON_RATIO, JointLimits, PairTube, TubePair

    ei = parse_vector("--bending-stiffness-Nm2", bending, 2)
    kb = parse_vector("--precurvature-per-m", precurvature, 2)
    for i in range(2):
        check_positive("--bending-stiffness-Nm2", ei[i])
        check_nonnegative("--precurvature-per-m", kb[i])
    if torsional is None:
        gj = ei / (1.0 + NITI_POISSON_RATIO)
    else:
        gj = parse_vector("--torsional-stiffness-Nm2", torsional, 2)
        for g in gj:
            check_positive("--torsional-stiffness-Nm2", g)
    lmin = check_nonnegative("--length-min-m", length_min)
    lmax = None if length_max is None else check_positive("--length-max-m", length_max)
    if tube_length is None:
        tl = max(DEFAULT_TUBE_LENGTH_M, lmax or 0.0, lmin)
    else:
        tl = check_positive("--tube-length-m", tube_length)
    if lmax is not None and lmax < lmin:
        raise ParameterError("--length-max-m",
                             f"must be >= --length-min-m = {lmin} m, got {lmax}")
    tubes = [PairTube(EI=ei[i], GJ=gj[i], precurvature=kb[i], length=tl) for i in range(2)]
    return TubePair(tubes[0], tubes[1], JointLimits(length_min=lmin, length_max=lmax))


def _tube_options(fn):
    fn = option(
        "--tube-length-m", "tube_length", aliases=("--tube-length",), type=float, default=None,
        help=f"Length of both tubes, m (default {DEFAULT_TUBE_LENGTH_M} m or "
             "--length-max-m).",
    )(fn)
    fn = option(
        "--torsional-stiffness-Nm2", "torsional", aliases=("--torsional-stiffness",),
        metavar="GJ1,GJ2", default=None,
        help="Torsional stiffness, N·m² (default EI/(1+0.3)).",
    )(fn)
    fn = option(
        "--precurvature-per-m", "precurvature", aliases=("--precurvature",),
        metavar="K1,K2", required=True,
        help="Precurvature of inner, outer tube about its own +y axis, 1/m.",
    )(fn)
    fn = option(
        "--bending-stiffness-Nm2", "bending", aliases=("--bending-stiffness",),
        metavar="EI1,EI2", required=True,
        help="Bending stiffness of inner, outer tube, N·m².",
    )(fn)
    return fn


@click.group()
def ctr() -> None:
    """Concentric tube pair kinematics (paper Sec. IV-B), SI units."""


@ctr.command("fk", short_help="Forward kinematics: curvature, tip pose, backbone.")
@_tube_options
@option("--theta-rad", "theta", aliases=("--theta",), metavar="T1,T2", required=True,
        help="Tube angles, rad.")
@option("--length-m", "length", aliases=("--length",), type=float, required=True,
        help="Extension l of the pair, m.")
@click.option("--nodes", type=int, default=None, help="Also output the backbone at N stations.")
@json_option("Print JSON.")
def fk(bending, precurvature, torsional, tube_length, theta, length, nodes, as_json) -> None:
    """Forward kinematics: curvature, tip position (eq. 13) and tip frame."""
    from flexteleop.mechanics.tubes.pair import backbone, forward_kinematics, resultant_curvature

    ext = check_nonnegative("--length-m", length)
    if tube_length is None:
        tube_length = max(DEFAULT_TUBE_LENGTH_M, ext)
    pair = _pair(bending, precurvature, torsional, tube_length)
    if ext > tube_length:
        raise ParameterError("--length-m", f"must be <= the tube length {tube_length:g} m "
                                         f"(--tube-length-m), got {ext:g} m")
    th = parse_vector("--theta-rad", theta, 2)
    joints = np.array([th[0], th[1], ext])
    pose = forward_kinematics(pair, joints)
    kappa = resultant_curvature(pair, th[0], th[1])
    out: dict[str, object] = {
        "joints": {"theta_rad": th.tolist(), "length_m": ext},
        "curvature_per_m": kappa.tolist(),
        "curvature_norm_per_m": float(np.hypot(kappa[0], kappa[1])),
        "tip_position_m": pose.position.tolist(),
        "tip_rotation": pose.rotation.tolist(),
        "stiffness_matrix_N_m2": pair.stiffness_matrix.tolist(),
    }
    if nodes is not None:
        if nodes < 2:
            raise ParameterError("--nodes", f"must be >= 2, got {nodes}")
        bb = backbone(pair, joints, n_nodes=nodes)
        out["backbone"] = {"s_m": bb.s.tolist(), "positions_m": bb.positions.tolist()}
    if as_json:
        emit_json(out)
        return
    x, y, z = pose.position
    click.echo(f"curvature [kx, ky] = [{kappa[0]:.6g}, {kappa[1]:.6g}] 1/m")
    click.echo(f"tip position      = [{x:.6g}, {y:.6g}, {z:.6g}] m")
    click.echo("tip rotation      = " + "; ".join(
        "[" + ", ".join(f"{v:.6g}" for v in row) + "]" for row in pose.rotation))
    if nodes is not None:
        click.echo(f"backbone: {nodes} stations (use --json for the points)")


@ctr.command("ik", short_help="Closed-form inverse kinematics of a tip position.")
@_tube_options
@option("--tip-m", "tip", aliases=("--tip",), metavar="X,Y,Z", required=True,
        help="Target tip position, m.")
@option("--length-max-m", "length_max", aliases=("--length-max",), type=float, default=None,
        help="Largest extension, m (default: tube length).")
@option("--length-min-m", "length_min", aliases=("--length-min",), type=float, default=0.0,
        show_default=True, help="Smallest extension, m.")
@option("--reference-rad-m", "reference", aliases=("--reference",), metavar="T1,T2,L",
        default=None,
              help="Current joints (rad, rad, m): sort solutions closest first.")
@click.option("--nearest", is_flag=True,
              help="If unreachable, report the nearest reachable point instead of failing.")
@json_option("Print JSON.")
def ik(bending, precurvature, torsional, tube_length, tip, length_max, length_min,
       reference, nearest, as_json) -> None:
    """Closed-form inverse kinematics: tube angles and extension that reach --tip-m.

    An unreachable target exits with status 1 and its reason on stderr, unless
    --nearest is given.
    """
    from flexteleop.mechanics.tubes.pair import inverse_kinematics

    pair = _pair(bending, precurvature, torsional, tube_length, length_min, length_max)
    target = parse_vector("--tip-m", tip, 3)
    ref = None if reference is None else parse_vector("--reference-rad-m", reference, 3)
    try:
        res = inverse_kinematics(pair, target, nearest=nearest, reference=ref)
    except UnreachableTargetError as exc:
        raise UnreachableTargetError(
            f"--tip-m: {exc}; give a reachable target, or --nearest for the nearest reachable "
            "point", exc.reason) from None
    out = {
        "target_m": res.target_m.tolist(),
        "reached": res.reached,
        "reason": res.reason,
        "achieved_m": res.achieved_m.tolist(),
        "error_m": res.error_m,
        "solutions": [
            {"theta_rad": [float(q[0]), float(q[1])], "length_m": float(q[2])}
            for q in res.solutions_rad_m
        ],
    }
    if as_json:
        emit_json(out)
        return
    if not res.reached:
        click.echo(
            f"target unreachable ({res.reason}); nearest reachable point "
            f"[{', '.join(f'{v:.6g}' for v in res.achieved_m)}] m, {res.error_m:.3g} m away",
        )
    for i, q in enumerate(res.solutions_rad_m):
        click.echo(f"solution {i + 1}: theta = [{q[0]:.9g}, {q[1]:.9g}] rad, length = {q[2]:.9g} m")
