"""Tube models behind the spatial system: the Protocols, and the joint helpers of the
two shipped models.

* :class:`TubePlantModel`: what a simulated plant needs of a tube model (set the joints,
  solve under a tip load, the backbone, the stability verdict);
* :class:`TubeControllerModel`: what a model-based controller needs (the tip under a
  load, its Jacobian and compliance, the joint limits);
* the tube pair's branch choice of the closed-form inverse kinematics (eq. (13),
  :mod:`flexteleop.mechanics.tubes.pair`): :func:`solve_ik_nearest`,
  :func:`solve_ik_nearest_fast` and its compiled core :func:`ik_nearest_core`;
* the N-tube robot's joint box and projection (:func:`joint_limits`,
  :func:`project_joints`, ``docs/tubes.md``).

:class:`~flexteleop.mechanics.tubes.torsional.solver.TubeLoopSolver` is a
:class:`TubePlantModel` and a :class:`TubeControllerModel` for the N-tube robot (its
joints are ``[α_1 … α_N, β_1 … β_N]`` per tube).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from flexteleop._validation import as_vector
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import UnreachableTargetError
from flexteleop.mechanics.tubes.pair import TubePair, ik_core, inverse_kinematics, tip_position_fast
from flexteleop.mechanics.tubes.torsional import TubeRobot

__all__ = ["IKChoice", "TubeControllerModel", "TubePlantModel", "ik_nearest_core",
           "joint_limits", "kinematic_tip", "project_joints", "solve_ik_nearest",
           "solve_ik_nearest_fast"]

Array = FloatArray


@runtime_checkable
class TubePlantModel(Protocol):
    """What a simulated plant needs of a tube model (the loop solver of the N-tube robot)."""

    def solve(self, rotations_rad: ArrayLike, translations_m: ArrayLike,
              tip_force_N: ArrayLike | None = None) -> FloatArray:
        """Equilibrium at the joints under a dead tip force (N); the tip (3,), m."""
        ...

    def backbone(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``s`` (n,) m, positions (n, 3) m, frames (n, 3, 3) at the last solution."""
        ...

    def stability(self) -> tuple[bool, float]:
        """Stability verdict and margin (<= 0 unstable) at the last solution."""
        ...

    def position_jacobian(self) -> FloatArray:
        """Loaded tip-position Jacobian (3, J) at the last solution (joint load map)."""
        ...


@runtime_checkable
class TubeControllerModel(Protocol):
    """What a model-based spatial controller needs of a tube model."""

    def solve(self, rotations_rad: ArrayLike, translations_m: ArrayLike,
              tip_force_N: ArrayLike | None = None) -> FloatArray:
        """The tip under a load: (3,), m."""
        ...

    def position_jacobian(self) -> FloatArray:
        """Tip Jacobian in the joints (3, J) at the last solution."""
        ...

    def position_sensitivity(self) -> tuple[FloatArray, FloatArray]:
        """Jacobian (3, J) and tip compliance (3, 3) m/N at the last solution."""
        ...

    def stability(self) -> tuple[bool, float]:
        """Stability verdict and margin at the last solution."""
        ...

    def reset(self) -> None:
        """Forget the warm start."""
        ...


_TWO_PI = 2.0 * np.pi


@short_repr
@dataclass(frozen=True)
class IKChoice:
    """Joints chosen for a target tip.

    Parameters
    ----------
    joints_rad_m : ndarray, shape (3,)
        ``[θ1, θ2, l]``, rad, rad, m; angles unwrapped to lie nearest the reference.
    saturated : bool
        The target was unreachable and the nearest reachable point was used.
    achieved_m : ndarray, shape (3,)
        Tip the chosen joints reach (kinematic model), m.
    reason : str
        Why the target was unreachable (``""`` when reached).
    """

    joints_rad_m: Array
    saturated: bool
    achieved_m: Array
    reason: str


def _unwrap_to(joints: Array, reference: Array) -> Array:
    out = np.array(joints, dtype=np.float64)
    for i in (0, 1):
        out[i] = reference[i] + (out[i] - reference[i] + np.pi) % _TWO_PI - np.pi
    return out


def _closest(solutions: list[Array], reference: Array) -> Array:
    cands = [_unwrap_to(np.asarray(s, dtype=np.float64), reference) for s in solutions]
    # Branches share l; the angle distance decides. l is weighted per millimetre.
    dist = [
        float(np.sum((c[:2] - reference[:2]) ** 2) + ((c[2] - reference[2]) / 1e-3) ** 2)
        for c in cands
    ]
    return cands[int(np.argmin(dist))]


def kinematic_tip(pair: TubePair, joints: Array) -> Array:
    """Tip position of the unloaded kinematic model, eq. (13), shape (3,), m."""
    j = np.asarray(joints, dtype=np.float64)
    return np.array(tip_position_fast(pair, float(j[0]), float(j[1]), float(j[2])))


def solve_ik_nearest(pair: TubePair, target: Array, reference: Array) -> IKChoice:
    """Closed-form IK of ``target`` (m), branch closest to ``reference`` joints.

    An unreachable target is replaced by the nearest reachable point (``saturated``
    is then True); this never raises for a finite target.

    Raises
    ------
    UnreachableTargetError
        Only if even the nearest-point projection fails (reported by
        :mod:`flexteleop.mechanics.tubes.pair`).
    """
    reference = np.asarray(reference, dtype=np.float64)
    try:
        res = inverse_kinematics(pair, target, reference=reference)
        saturated = not bool(res.reached)
    except UnreachableTargetError:
        res = inverse_kinematics(pair, target, nearest=True, reference=reference)
        saturated = True
    if not res.solutions_rad_m:
        raise UnreachableTargetError(
            f"inverse kinematics returned no solution for target {np.asarray(target)} m",
            getattr(res, "reason", "no_solution") or "no_solution",
        )
    joints = _closest([np.asarray(s) for s in res.solutions_rad_m], reference)
    achieved = kinematic_tip(pair, joints)
    reason = str(getattr(res, "reason", "")) if saturated else ""
    return IKChoice(joints, saturated, achieved, reason)


@njit(cache=True)
def ik_nearest_core(P, target, reference):  # pragma: no cover - compiled
    """Closed-form IK of ``target`` (3,) m, branch closest to ``reference`` (3,).

    Compiled twin of :func:`solve_ik_nearest` for a reachable target (same unwrapping
    and distance as ``_closest``). Returns ``(status, θ1, θ2, l)``; ``status`` is
    the :func:`flexteleop.mechanics.tubes.pair.ik_core` code (0 = reached).
    """
    r0 = reference[0]
    r1 = reference[1]
    r2 = reference[2]
    status, n, sols = ik_core(P, target[0], target[1], target[2], True, r0, r1)
    if status != 0:
        return status, 0.0, 0.0, 0.0
    best = math.inf
    b0 = b1 = b2 = 0.0
    for i in range(n):
        c0 = r0 + (sols[i, 0] - r0 + math.pi) % _TWO_PI - math.pi
        c1 = r1 + (sols[i, 1] - r1 + math.pi) % _TWO_PI - math.pi
        c2 = sols[i, 2]
        d = ((c0 - r0) ** 2 + (c1 - r1) ** 2) + ((c2 - r2) / 1e-3) ** 2
        if d < best:
            best = d
            b0, b1, b2 = c0, c1, c2
    return 0, b0, b1, b2


def solve_ik_nearest_fast(pair: TubePair, target: Array, reference: Array) -> Array | None:
    """:func:`solve_ik_nearest` for the control loop: the joints (3,), or None if unreachable.

    No checks: ``target`` (m) and ``reference`` must be finite float64 arrays of shape
    (3,). An unreachable target returns None; call :func:`solve_ik_nearest` then for the
    saturated choice.
    """
    status, t1, t2, ext = ik_nearest_core(pair.kernel_params, target, reference)
    if status != 0:
        return None
    return np.array([t1, t2, ext])


def joint_limits(robot: TubeRobot) -> tuple[Array, Array]:
    """Box limits of the J robot joints, ``(lo, hi)``, each shape (J,), rad and m.

    Rotations are unlimited (±inf). A group translation ``β_g`` lies in
    ``[−min L_i, 0]`` over the group's tubes; the ordering constraints between groups
    are applied by :func:`project_joints`.
    """
    n = robot.n_tubes
    lo = np.full(robot.n_joints, -np.inf)
    hi = np.full(robot.n_joints, np.inf)
    for k, grp in enumerate(robot.translation_groups):
        lo[n + k] = -min(robot.tubes[i].length_m for i in grp)
        hi[n + k] = 0.0
    return lo, hi


def project_joints(robot: TubeRobot, theta: Array, margin: float = 1e-4) -> tuple[Array, bool]:
    """Move robot joints ``theta`` (J,) into the joint limits; return them and whether
    anything moved.

    Limits (``docs/tubes.md``): ``β_i <= 0``; ``β_i + L_i >= margin`` for the innermost
    tube; ``β_inner <= β_outer``; ``β_inner + L_inner >= β_outer + L_outer``. ``margin``
    (m) keeps the innermost tube at least that far out of the base.

    Raises
    ------
    ParameterError
        ``theta`` is not J finite values.
    """
    n = robot.n_tubes
    q = as_vector("theta", theta, robot.n_joints).copy()
    groups = robot.translation_groups
    gi = [0] * n  # group of each tube
    for k, grp in enumerate(groups):
        for i in grp:
            gi[i] = k
    L = [t.length_m for t in robot.tubes]
    b0 = [float(q[n + gi[i]]) for i in range(n)]
    beta = [min(b, 0.0) for b in b0]
    beta[0] = max(beta[0], -L[0] + margin)
    for i in range(1, n):
        beta[i] = max(beta[i], beta[i - 1])
        beta[i] = min(beta[i], beta[i - 1] + L[i - 1] - L[i], 0.0)
        beta[i] = max(beta[i], -L[i])
    for k, grp in enumerate(groups):
        q[n + k] = beta[grp[0]]
    # grouped tubes share one value: re-derive per-tube β from the groups
    moved = any(abs(float(q[n + gi[i]]) - b0[i]) > 1e-15 for i in range(n))
    return q, moved
