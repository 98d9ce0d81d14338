"""Axis finishing shared by the plotting modules (labels, title, legend, grid)."""

from __future__ import annotations

from typing import Any

__all__ = ["figure_png", "label_axes"]


def label_axes(ax: Any, xlabel: str, ylabel: str, title: str, *,
               title_fontsize: float | None = None, legend_fontsize: float = 8,
               **grid_kw: Any) -> None:
    """Label ``ax``, give it a title, a legend and a light grid (``alpha=0.3``).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    xlabel, ylabel, title : str
        Labels with their units.
    title_fontsize : float, optional
        Points (default: matplotlib's).
    legend_fontsize : float
        Points.
    **grid_kw
        Passed to ``ax.grid`` (e.g. ``axis="y"``, ``which="both"``).
    """
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title_fontsize is None:
        ax.set_title(title)
    else:
        ax.set_title(title, fontsize=title_fontsize)
    ax.legend(fontsize=legend_fontsize)
    ax.grid(True, alpha=0.3, **grid_kw)


def figure_png(fig: Any, dpi: int = 120) -> bytes:
    """``fig`` as PNG bytes (nothing written; ``flexteleop run`` commits its files as one
    group)."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()
