"""The table of reproducible figures (scipy's ``METHODS`` pattern).

Figure modules call :func:`register` at import time. The table is filled lazily on
first use so that ``import flexteleop`` stays fast and does not import matplotlib.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from flexteleop._validation import check_seed
from flexteleop.core.registry import Registry
from flexteleop.core.reprs import short_repr

__all__ = ["EXPECTED_S", "FIGURES", "SHARED_WORK", "FigureConfig", "FigureResult",
           "expected_s", "figure_names", "get_figure", "register", "work_groups"]

# Modules that define figures, in report order. Each registers its figures on import.
_FIGURE_MODULES: tuple[str, ...] = (
    "flexteleop.figures.onedof_teleop",
    "flexteleop.figures.onedof_analysis",
    "flexteleop.figures.ctr_free_space",
    "flexteleop.figures.ctr_palpation",
    "flexteleop.figures.tubes_torsion",
    "flexteleop.figures.ctr5",
)


@dataclass(frozen=True)
class FigureConfig:
    """Options common to all figures.

    Parameters
    ----------
    progress : bool
        Show progress bars for long computations.
    seed : int
        Seed for every random number used (sensor noise, sampling), in [0, 2**32 - 1].

    Raises
    ------
    ParameterError
        A seed outside that range or not an integer.
    """

    progress: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "seed", check_seed("seed", self.seed))


@short_repr
@dataclass
class FigureResult:
    """What one figure produces.

    Parameters
    ----------
    name : str
        Figure name, e.g. ``"fig3"``; files are written as ``<name>.png``/``<name>.csv``.
    figure : matplotlib.figure.Figure
        The drawing.
    table : mapping of str to ndarray, each shape (n_rows,)
        The data behind the drawing, written to ``<name>.csv`` (unit-suffixed columns).
    summary : dict
        Numbers for ``summary.json`` under the key ``name`` (JSON-serialisable, finite).
    report : str
        A Markdown section for ``REPORT.md`` setting the paper's claims beside results.
    extra_tables : mapping of str to mapping
        More tables, written to ``<name>_<key>.csv``.
    """

    name: str
    figure: Any
    table: Mapping[str, Any]
    summary: dict[str, Any]
    report: str
    extra_tables: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


FigureFunction = Callable[[FigureConfig], FigureResult]

#: name -> figure function, in report order; each figure module registers on import.
FIGURES: Registry[FigureFunction] = Registry("figure", _FIGURE_MODULES)


def register(name: str, description: str) -> Callable[[FigureFunction], FigureFunction]:
    """Decorator adding a figure function to :data:`FIGURES` under ``name``."""
    return FIGURES.decorator(name, description)


def figure_names() -> list[str]:
    """All registered figure names, in report order."""
    return FIGURES.names()


def get_figure(name: str) -> FigureFunction:
    """Return the figure function for ``name``; raise :class:`UnknownNameError` if unknown."""
    return FIGURES[name]


#: Figures that reuse one computation through an in-process cache, so that a parallel
#: ``reproduce`` runs each group in one process, in this order (found by profiling
#: ``reproduce``; fig11 and fig12 share the free-space run of ``free_space_run``).
SHARED_WORK: tuple[tuple[str, ...], ...] = (
    ("fig11", "fig12"),
)

#: Rough time of each figure alone, s, in one worker process (one thread) of a 2-core
#: machine with the numba cache warm (measured on a mostly idle machine, 113 s in all):
#: ``reproduce`` starts the longest first and estimates the time left from these. Only
#: an estimate; a figure not listed counts as :data:`DEFAULT_EXPECTED_S`.
EXPECTED_S: dict[str, float] = {
    "fig3": 0.4, "fig4": 0.3, "transparency": 0.6, "passivity": 5.3, "gain-tradeoff": 17.0,
    "stability-map": 1.5, "digital-stability": 24.0, "palpation": 0.4,
    "force-scale-free": 0.4, "fig11": 1.1, "fig12": 0.2, "ctr-palpation": 21.0,
    "tubes-torsion": 1.6, "ctr5-tracking": 2.5, "ctr5-stability": 18.0,
    "torsion-cost": 1.2, "ctr5-palpation": 15.0,
}
DEFAULT_EXPECTED_S = 2.0


def expected_s(name: str) -> float:
    """The rough time of figure ``name`` alone, s (:data:`EXPECTED_S`)."""
    return EXPECTED_S.get(name, DEFAULT_EXPECTED_S)


def work_groups(names: list[str]) -> list[tuple[str, ...]]:
    """Split figure ``names`` into groups to run in one process each, longest first.

    Figures of one :data:`SHARED_WORK` group that are both asked for go together (in
    that group's order); every other figure is a group of its own. Groups are sorted by
    their summed :func:`expected_s`, longest first (ties keep report order), which is
    the classic longest-processing-time rule for spreading them over workers.

    Parameters
    ----------
    names : list of str
        Figure names, each at most once.

    Returns
    -------
    list of tuple of str
        Every name exactly once.
    """
    asked = set(names)
    groups: list[tuple[str, ...]] = []
    placed: set[str] = set()
    for name in names:
        if name in placed:
            continue
        group = next((tuple(n for n in g if n in asked) for g in SHARED_WORK if name in g),
                     (name,))
        groups.append(group)
        placed.update(group)
    order = {g: i for i, g in enumerate(groups)}
    return sorted(groups, key=lambda g: (-sum(expected_s(n) for n in g), order[g]))
