"""Palpation survey: the stiffness the operator feels at several tissue sites.

At each site the master is pushed ``indentation`` past the tissue surface along the
inward normal; :func:`~flexteleop.ctr.transmitted_stiffness` gives the 3×3
stiffness the operator feels, and its normal component is compared with the local
tissue stiffness. An inclusion is *detectable* when the felt normal stiffness on it
differs from the background's by at least the human stiffness discrimination threshold
(Weber fraction ≈ 23 %, Jones & Hunter 1990, the paper's ref. [10]).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_finite_array, as_vector, check_positive
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import BoolArray
from flexteleop.ctr.analysis.steady_state import (
    CtrSteadyState,
    StiffnessResult,
    steady_state,
    transmitted_stiffness,
)
from flexteleop.ctr.analysis.steady_state import _StaticController as _Static
from flexteleop.errors import FlexTeleopError, ParameterError
from flexteleop.mechanics.tubes.model import solve_ik_nearest
from flexteleop.mechanics.tubes.pair import TubePair
from flexteleop.spatial.interfaces import Array, Environment
from flexteleop.spatial.palpation import (
    JONES_HUNTER_THRESHOLD,
    FeltStiffness,
    PalpationScan,
    felt_stiffness,
)

__all__ = [
    "JONES_HUNTER_THRESHOLD",
    "FeltStiffness",
    "PalpationScan",
    "PalpationSurvey",
    "felt_stiffness",
    "palpation_scan",
    "palpation_survey",
]



def _unit_normal(normal: ArrayLike) -> Array:
    """``normal`` as a unit 3-vector; a zero vector is a :class:`ParameterError`."""
    n = as_vector("normal", normal, 3)
    norm = float(np.linalg.norm(n))
    if not norm > 0.0:
        raise ParameterError("normal", "must be a nonzero vector")
    return n / norm


@short_repr
@dataclass(frozen=True)
class PalpationSurvey:
    """Felt stiffness at each site, per controller.

    Parameters
    ----------
    sites : ndarray, shape (k, 3)
        Surface points pressed, m.
    normal : ndarray, shape (3,)
        Outward surface normal (the master presses along ``−normal``).
    tissue_stiffness : ndarray, shape (k,)
        Local tissue stiffness at the contact point of each site, N/m.
    felt_normal : dict of str to ndarray, shape (k,)
        Normal component ``nᵀ K n`` of the felt stiffness, N/m, per controller.
    force_ratio : dict of str to ndarray, shape (k,)
        ``|fh| / |fe|`` (operator force over tissue force) at each site, per controller.
    tip_offset : dict of str to ndarray, shape (k,)
        Tangential distance between the tip and the master at steady state, m.
    results : dict of str to list of StiffnessResult
        Full results (3×3 stiffness, steady states).
    inclusion : ndarray of bool, shape (k,)
        Sites flagged as on the inclusion.
    """

    sites: Array
    normal: Array
    tissue_stiffness: Array
    felt_normal: dict[str, Array]
    force_ratio: dict[str, Array]
    tip_offset: dict[str, Array]
    results: dict[str, list[StiffnessResult]]
    inclusion: BoolArray

    def contrast(self, name: str) -> float:
        """Relative felt-stiffness contrast, inclusion vs background, for ``name`` (1)."""
        k = self.felt_normal[name]
        k_bg = float(np.mean(k[~self.inclusion]))
        return float((np.mean(k[self.inclusion]) - k_bg) / k_bg)

    def tissue_contrast(self) -> float:
        """The same contrast for the tissue itself (1)."""
        k = self.tissue_stiffness
        k_bg = float(np.mean(k[~self.inclusion]))
        return float((np.mean(k[self.inclusion]) - k_bg) / k_bg)

    def detectable(self, name: str, threshold: float = JONES_HUNTER_THRESHOLD) -> bool:
        """True if ``|contrast(name)| >= threshold``."""
        return abs(self.contrast(name)) >= threshold


def palpation_survey(
    pair: TubePair,
    controllers: Mapping[str, object],
    environment: Environment,
    sites: ArrayLike,
    normal: ArrayLike,
    joints0: ArrayLike,
    *,
    indentation: float = 2e-3,
    inclusion: Sequence[bool] | None = None,
    delta: float = 2e-4,
    progress: object = None,
) -> PalpationSurvey:
    """Press at each site with each controller and measure the felt stiffness.

    Parameters
    ----------
    pair : TubePair
        Slave tube pair.
    controllers : mapping of str to controller
        Controllers with ``static_command`` (e.g. proposed and conventional).
    environment : Environment
        Tissue.
    sites : array_like, shape (k, 3)
        Surface points, m.
    normal : array_like, shape (3,)
        Outward surface normal at the sites.
    joints0 : array_like, shape (3,)
        Starting joints of the first steady state, rad, rad, m.
    indentation : float
        Master displacement past the surface along ``−normal``, m.
    inclusion : sequence of bool, optional
        Which sites lie on the inclusion (default: stiffness above the mean).
    delta : float
        Finite-difference step, m.
    progress : callable, optional
        ``progress(done, total)``.
    """
    pts = as_finite_array("sites", sites, (None, 3))
    n = _unit_normal(normal)
    depth = check_positive("indentation", indentation)
    felt: dict[str, Array] = {}
    ratio: dict[str, Array] = {}
    offset: dict[str, Array] = {}
    results: dict[str, list[StiffnessResult]] = {}
    k_tissue = np.array([environment.contact(pt - 1e-9 * n).stiffness for pt in pts])
    total = len(controllers) * len(pts)
    done = 0
    for name, ctrl in controllers.items():
        res_list: list[StiffnessResult] = []
        ref = as_vector("joints0", joints0, 3)
        for pt in pts:
            p = pt - depth * n
            # Start from the kinematic solution at the master position (a previous site's
            # joints may lie in the basin of another, spurious, rest state).
            guess = solve_ik_nearest(pair, p, ref).joints_rad_m
            r = transmitted_stiffness(pair, ctrl, environment, p, guess, delta=delta)  # type: ignore[arg-type]
            res_list.append(r)
            done += 1
            if callable(progress):
                progress(done, total)
        results[name] = res_list
        felt[name] = np.array([r.along(n) for r in res_list])
        ratio[name] = np.array([
            float(np.linalg.norm(r.base.operator_force_N))
            / max(float(np.linalg.norm(r.base.tip_force_N)), 1e-300)
            for r in res_list
        ])
        offset[name] = np.array([
            float(np.linalg.norm((r.base.tip_m - r.base.master_position_m)
                                 - np.dot(r.base.tip_m - r.base.master_position_m, n) * n))
            for r in res_list
        ])
    incl = (
        np.asarray(inclusion, dtype=bool)
        if inclusion is not None
        else k_tissue > 0.5 * (k_tissue.min() + k_tissue.max())
    )
    return PalpationSurvey(pts, n, k_tissue, felt, ratio, offset, results, incl)


def palpation_scan(
    pair: TubePair,
    controller: object,
    environment: Environment,
    sites: ArrayLike,
    normal: ArrayLike,
    center: ArrayLike,
    joints0: ArrayLike,
    *,
    indentation: float = 2e-3,
    delta: float = 2e-4,
    bistable_tol: float = 1e-5,
    xtol: float = 1e-9,
    felt_at: Sequence[int] | None = None,
) -> PalpationScan:
    """Press at each site of a line, from both ends, and measure the felt stiffness.

    The steady states are continued along the line in both directions (each start is
    the previous site's joints, the inverse kinematics of the master position as the
    fallback); where the two sweeps disagree (tip positions more than ``bistable_tol`` m
    apart) the site is flagged ``bistable``. The felt stiffness is :func:`felt_stiffness`
    of the steady-state operator force on the forward sweep's branch (the backward one
    where the forward sweep found none), each difference started from the base state's
    joints. Where the controller saturates (its target leaves the workspace) at the site
    or in a difference, no felt stiffness is computed (``saturated``).

    Parameters
    ----------
    pair, controller, environment
        As for :func:`palpation_survey`.
    sites : array_like, shape (k, 3)
        Surface points in scan order, m.
    normal : array_like, shape (3,)
        Outward surface normal.
    center : array_like, shape (3,)
        Inclusion centre (for the offsets), m.
    joints0 : array_like, shape (3,)
        Reference joints for the first IK start, rad, rad, m.
    indentation : float
        Press depth past the surface, m.
    delta : float
        Coarse probe step of :func:`felt_stiffness`, m.
    bistable_tol : float
        m.
    xtol : float
        Relative tolerance of each :func:`steady_state`.
    felt_at : sequence of int, optional
        Indices of the sites where the felt stiffness is measured (default: all); the
        others are only continued through (``found`` False there).

    Raises
    ------
    ParameterError
        ``sites`` not (k, 3) finite with k >= 2 and distinct first and last sites,
        ``normal`` zero, or another argument of the wrong shape or sign.
    """
    pts = as_finite_array("sites", sites, (None, 3))
    n = _unit_normal(normal)
    c = as_vector("center", center, 3)
    depth = check_positive("indentation", indentation)
    ref = as_vector("joints0", joints0, 3)
    ctrl = cast(_Static, controller)
    k = len(pts)
    direction = pts[-1] - pts[0] if k else np.zeros(3)
    if not float(np.linalg.norm(direction)) > 0.0:
        raise ParameterError("sites", "need at least 2 sites, the first and last distinct "
                                      "(they set the scan direction)")
    direction = direction / float(np.linalg.norm(direction))
    offsets = (pts - c) @ direction

    def sweep(order: Sequence[int]) -> list[CtrSteadyState | None]:
        out: list[CtrSteadyState | None] = [None] * k
        start: Array | None = None
        for i in order:
            p = pts[i] - depth * n
            ik = solve_ik_nearest(pair, p, ref).joints_rad_m
            for guess in ([start] if start is not None else []) + [ik]:
                try:
                    out[i] = steady_state(pair, ctrl, environment, p, guess, xtol=xtol)
                    break
                except FlexTeleopError:
                    out[i] = None
            start = None if out[i] is None else out[i].joints_rad_m  # type: ignore[union-attr]
        return out

    fwd = sweep(range(k))
    bwd = sweep(range(k - 1, -1, -1))
    felt: list[FeltStiffness | None] = []
    tip = pts.copy()
    offset = np.zeros(k)
    ratio = np.zeros(k)
    bistable = np.zeros(k, dtype=bool)
    saturated = np.zeros(k, dtype=bool)
    for i in range(k):
        a, b = fwd[i], bwd[i]
        if a is not None and b is not None:
            bistable[i] = float(np.linalg.norm(a.tip_m - b.tip_m)) > bistable_tol
        base = a if a is not None else b
        if base is None:
            felt.append(None)
            continue

        def fh(p: Array, base: CtrSteadyState = base) -> Array:
            ss = steady_state(pair, ctrl, environment, p, base.joints_rad_m, xtol=xtol)
            if ss.saturated:
                raise _Saturated
            return ss.operator_force_N

        if base.saturated:
            saturated[i] = True
            felt.append(None)
        elif felt_at is not None and i not in felt_at:
            felt.append(None)
        else:
            try:
                felt.append(felt_stiffness(fh, base.master_position_m, n, delta))
            except _Saturated:
                saturated[i] = True
                felt.append(None)
            except FlexTeleopError:
                felt.append(None)
        tip[i] = base.tip_m
        rel = base.tip_m - base.master_position_m
        offset[i] = float(np.linalg.norm(rel - np.dot(rel, n) * n))
        ratio[i] = float(np.linalg.norm(base.operator_force_N)) / max(
            float(np.linalg.norm(base.tip_force_N)), 1e-300)
    found = np.array([f is not None for f in felt])
    return PalpationScan(pts, offsets, felt, tip, offset, ratio, bistable, found, saturated)


class _Saturated(FlexTeleopError):
    """A steady state of a felt-stiffness difference saturated the controller."""
