"""Tissue environments for the CTR tip: free space, a plane and a sphere.

Each is a unilateral, frictionless spring: it pushes the tip along the outward surface
normal with ``f = k(x) · depth`` only while the tip penetrates. The stiffness ``k`` may
vary across the surface (:class:`InclusionStiffness`: soft background, hard inclusion).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from flexteleop._validation import as_vector, check_positive
from flexteleop.ctr.interfaces import Array, Contact
from flexteleop.errors import ParameterError

__all__ = [
    "CtrFreeSpace",
    "InclusionStiffness",
    "PlaneTissue",
    "SphereTissue",
    "StiffnessMap",
    "UniformStiffness",
]

class StiffnessMap(Protocol):
    """Local tissue stiffness (N/m) at a surface point (m, shape (3,))."""

    def __call__(self, point: Array) -> float: ...


@dataclass(frozen=True)
class UniformStiffness:
    """The same stiffness ``k`` (N/m) everywhere."""

    k: float

    def __post_init__(self) -> None:
        check_positive("k", self.k)

    def __call__(self, point: Array) -> float:
        return float(self.k)


@dataclass(frozen=True)
class InclusionStiffness:
    """Soft background with a hard, roughly circular inclusion under the surface.

    ``k(x) = k_soft + (k_hard − k_soft) · σ((radius − |x − center|) / edge)`` with σ the
    logistic function, so ``k`` is smooth (root finders stay happy) and equals
    ``k_hard`` well inside the inclusion and ``k_soft`` well outside.

    Parameters
    ----------
    k_soft, k_hard : float
        Background and inclusion stiffness, N/m.
    center : array_like, shape (3,)
        Inclusion centre, m (distance is measured in 3-D from it).
    radius : float
        Inclusion radius, m.
    edge : float
        Width of the transition, m.
    """

    k_soft: float
    k_hard: float
    center: ArrayLike
    radius: float
    edge: float = 0.3e-3

    def __post_init__(self) -> None:
        check_positive("k_soft", self.k_soft)
        check_positive("k_hard", self.k_hard)
        check_positive("radius", self.radius)
        check_positive("edge", self.edge)
        object.__setattr__(self, "center", as_vector("center", self.center, 3))

    def __call__(self, point: Array) -> float:
        d = float(np.linalg.norm(np.asarray(point) - np.asarray(self.center, dtype=np.float64)))
        x = (self.radius - d) / self.edge
        w = 0.5 * (1.0 + np.tanh(0.5 * x))  # logistic, overflow-free
        return float(self.k_soft + (self.k_hard - self.k_soft) * w)


@dataclass(frozen=True)
class CtrFreeSpace:
    """No tissue: the tip never touches anything."""

    def contact(self, position: Array) -> Contact:
        return Contact(0.0, np.array([0.0, 0.0, 1.0]), 0.0)


def _as_map(stiffness: StiffnessMap | float) -> StiffnessMap:
    if isinstance(stiffness, int | float):
        return UniformStiffness(float(stiffness))
    if not callable(stiffness):
        raise ParameterError("stiffness", "must be a number (N/m) or a StiffnessMap")
    return stiffness


@dataclass(frozen=True)
class PlaneTissue:
    """Tissue filling the half-space behind a plane.

    Parameters
    ----------
    point : array_like, shape (3,)
        A point of the surface, m.
    normal : array_like, shape (3,)
        Outward normal (pointing out of the tissue, towards the robot); normalised.
    stiffness : float or StiffnessMap
        Tissue stiffness, N/m, evaluated at the contact point (projection of the tip
        on the surface).
    """

    point: ArrayLike
    normal: ArrayLike
    stiffness: StiffnessMap | float = 50.0
    _map: StiffnessMap = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", as_vector("point", self.point, 3))
        n = as_vector("normal", self.normal, 3)
        norm = float(np.linalg.norm(n))
        if norm == 0.0:
            raise ParameterError("normal", "must be a non-zero vector")
        object.__setattr__(self, "normal", n / norm)
        object.__setattr__(self, "_map", _as_map(self.stiffness))

    def contact(self, position: Array) -> Contact:
        n = np.asarray(self.normal, dtype=np.float64)
        depth = float(-np.dot(np.asarray(position) - np.asarray(self.point, dtype=np.float64), n))
        foot = np.asarray(position) + max(depth, 0.0) * n
        return Contact(max(depth, 0.0), n, float(self._map(foot)))


@dataclass(frozen=True)
class SphereTissue:
    """A spherical organ: tissue inside a sphere.

    Parameters
    ----------
    center : array_like, shape (3,)
        Sphere centre, m.
    radius : float
        Sphere radius, m.
    stiffness : float or StiffnessMap
        Tissue stiffness, N/m, evaluated at the radial projection of the tip on the
        surface.
    """

    center: ArrayLike
    radius: float
    stiffness: StiffnessMap | float = 50.0
    _map: StiffnessMap = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", as_vector("center", self.center, 3))
        check_positive("radius", self.radius)
        object.__setattr__(self, "_map", _as_map(self.stiffness))

    def contact(self, position: Array) -> Contact:
        center = np.asarray(self.center, dtype=np.float64)
        d = np.asarray(position, dtype=np.float64) - center
        r = float(np.linalg.norm(d))
        n = d / r if r > 0.0 else np.array([0.0, 0.0, 1.0])
        depth = self.radius - r
        foot = center + self.radius * n
        return Contact(max(depth, 0.0), n, float(self._map(foot)))

