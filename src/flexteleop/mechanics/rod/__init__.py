"""Static Cosserat rod (paper Sec. IV-C, eqs. 14–18) and curvature from measured shape.

Public names: :class:`Rod`, :func:`solve_rod`, :class:`RodSolution`,
:class:`RodSolver` (preallocated fast path), :func:`solve_rod_fast` (compiled, plain
arrays), :func:`compare_one_pass`, :func:`tube_stiffness`, :func:`estimate_curvature`,
:class:`CurvatureEstimate`, :class:`CurvatureEstimator` (precomputed fast path).
See ``docs/rod.md``.
"""

from flexteleop.mechanics.rod._curvature import (
    CurvatureEstimate,
    CurvatureEstimator,
    estimate_curvature,
)
from flexteleop.mechanics.rod._kernels import INTEGRATOR_ORDER, solve_rod_fast
from flexteleop.mechanics.rod._rod import PiecewiseConstantCurvature, Rod, tube_stiffness
from flexteleop.mechanics.rod._solve import (
    OnePassComparison,
    RodSolution,
    RodSolver,
    compare_one_pass,
    solve_rod,
)

__all__ = [
    "INTEGRATOR_ORDER",
    "CurvatureEstimate",
    "CurvatureEstimator",
    "OnePassComparison",
    "PiecewiseConstantCurvature",
    "Rod",
    "RodSolution",
    "RodSolver",
    "compare_one_pass",
    "estimate_curvature",
    "solve_rod",
    "solve_rod_fast",
    "tube_stiffness",
]
