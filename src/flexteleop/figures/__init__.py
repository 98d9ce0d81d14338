"""The paper's figures and the project's extra analyses, each a function in one table.

A figure function takes a :class:`FigureConfig` and returns a :class:`FigureResult`
(its data, its drawing, its summary numbers and its report section). The CLI's
``reproduce`` command dispatches from :data:`FIGURES`.
"""

from flexteleop.figures.registry import (
    FIGURES,
    FigureConfig,
    FigureResult,
    figure_names,
    get_figure,
    register,
)

__all__ = ["FIGURES", "FigureConfig", "FigureResult", "figure_names", "get_figure", "register"]
