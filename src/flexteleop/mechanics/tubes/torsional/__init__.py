"""N-tube concentric tube robot with torsion (Rucker et al. 2010; Dupont et al. 2010).

Public names: :class:`TubeRobot` (robot description, TOML loading, ``solve``,
``solver``), :class:`Tube`, :class:`PrecurvedSection`, :class:`TubeSolution`,
:class:`TubeLoopSolver`, :func:`solve_tubes`, :func:`shipped_robots`,
:func:`inverse_kinematics_tubes`, :class:`TubeIKResult`, :class:`PackedTubes` (the
robot's constants as the solver reads them, ``TubeRobot.packed``). See ``docs/tubes.md``.

numba is imported only when a solve is first made (the kernels live in ``_kernels``).
"""

from .robot import PackedTubes, PrecurvedSection, Tube, TubeRobot, shipped_robots

__all__ = [
    "PackedTubes",
    "PrecurvedSection",
    "Tube",
    "TubeIKResult",
    "TubeLoopSolver",
    "TubeRobot",
    "TubeSolution",
    "inverse_kinematics_tubes",
    "shipped_robots",
    "solve_tubes",
]


def __getattr__(name: str) -> object:
    # Lazy: keeps `import flexteleop.mechanics.tubes.torsional` free of numba.
    if name in ("TubeLoopSolver", "TubeSolution", "solve_tubes"):
        from . import solver

        return getattr(solver, name)
    if name in ("TubeIKResult", "inverse_kinematics_tubes"):
        from . import ik

        return getattr(ik, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
