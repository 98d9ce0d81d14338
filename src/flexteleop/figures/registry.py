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

__all__ = ["FIGURES", "FigureConfig", "FigureResult", "figure_names", "get_figure", "register"]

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
