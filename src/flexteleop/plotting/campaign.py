"""Drawing a campaign: a metric over two axes, the stable region outlined.

Takes :class:`~flexteleop.campaigns.CampaignPlotData` (computed by
:func:`~flexteleop.campaigns.campaign_plot_data`); only this module imports matplotlib.
A full grid is a heat map (one cell per case, seeds averaged); anything else (sampled
axes, a partial grid) is a scatter. The stable region (``stable_bool``) is outlined in
black: the border of the stable cells on a grid; on a scatter, unstable cases are
drawn as crosses. An analytic boundary, when present, is a dashed red line.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flexteleop.files import atomic_path

__all__ = ["plot_campaign", "save_campaign_plot"]


def _edges(c: np.ndarray, log: bool) -> np.ndarray:
    if c.size == 1:
        return np.array([c[0] / 2, c[0] * 2]) if log else np.array([c[0] - 0.5, c[0] + 0.5])
    v = np.log10(c) if log else c
    mid = 0.5 * (v[1:] + v[:-1])
    e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return 10.0 ** e if log else e


def _outline(ax: Any, xe: np.ndarray, ye: np.ndarray, stable: np.ndarray) -> None:
    """Draw the border of the union of stable cells (edges towards a cell that is not
    stable, or towards the outside)."""
    ny, nx = stable.shape
    ok = stable == 1.0

    def is_ok(iy: int, ix: int) -> bool:
        return 0 <= iy < ny and 0 <= ix < nx and bool(ok[iy, ix])

    segs = []
    for iy, ix in zip(*np.nonzero(ok), strict=True):
        x0, x1, y0, y1 = xe[ix], xe[ix + 1], ye[iy], ye[iy + 1]
        if not is_ok(iy, ix - 1):
            segs.append([(x0, y0), (x0, y1)])
        if not is_ok(iy, ix + 1):
            segs.append([(x1, y0), (x1, y1)])
        if not is_ok(iy - 1, ix):
            segs.append([(x0, y0), (x1, y0)])
        if not is_ok(iy + 1, ix):
            segs.append([(x0, y1), (x1, y1)])
    if segs:
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors="k", linewidths=2.0,
                                         label="stable region (simulation)"))


def plot_campaign(data: Any, fig: Any = None) -> Any:
    """Draw ``data`` (one panel per combination of the other axes); return the figure.

    The figure's axes carry the axis keys as labels (their units are those of the
    scenario keys, ``docs/scenarios.md``) and the metric name (with its unit suffix)
    on the colour bar.
    """
    import matplotlib

    if fig is None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(data.panels)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    if fig is None:
        fig = plt.figure(figsize=(4.6 * cols + 0.8, 3.8 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False)
    values = np.concatenate([p.value.ravel() for p in data.panels])
    finite = values[np.isfinite(values)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin - 0.5, vmax + 0.5
    mappable = None
    for k, p in enumerate(data.panels):
        ax = axes[k // cols][k % cols]
        if p.full_grid:
            xe, ye = _edges(p.x, data.log_x), _edges(p.y, data.log_y)
            mappable = ax.pcolormesh(xe, ye, np.ma.masked_invalid(p.value), vmin=vmin,
                                     vmax=vmax, cmap="viridis", shading="flat")
            _outline(ax, xe, ye, p.stable)
        else:
            gx, gy = np.meshgrid(p.x, p.y)
            ok = np.isfinite(p.value)
            mappable = ax.scatter(gx[ok], gy[ok], c=p.value[ok], vmin=vmin, vmax=vmax,
                                  cmap="viridis", edgecolors="k")
            bad = p.stable == 0.0
            ax.scatter(gx[bad], gy[bad], marker="x", color="r", label="unstable")
        if p.boundary_x is not None and p.boundary_y is not None:
            ax.plot(p.boundary_x, p.boundary_y, "r--", linewidth=2.0,
                    label="analytic boundary (poles)")
            ax.legend(loc="best", fontsize="small")
        if data.log_x:
            ax.set_xscale("log")
        if data.log_y:
            ax.set_yscale("log")
        if data.x_labels is not None:
            ax.set_xticks(p.x, data.x_labels, rotation=20, fontsize="small")
        if data.y_labels is not None:
            ax.set_yticks(p.y, data.y_labels, fontsize="small")
        ax.set_xlabel(data.x)
        ax.set_ylabel(data.y)
        ax.set_title(p.title or data.name, fontsize="medium")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    if mappable is not None:
        fig.colorbar(mappable, ax=axes.ravel().tolist(), label=data.metric)
    fig.suptitle(f"{data.name}: {data.metric} (stable region outlined)")
    return fig


def save_campaign_plot(data: Any, path: str | os.PathLike[str],
                       metadata: Mapping[str, str] | None = None) -> Path:
    """Draw ``data`` and write it as a PNG atomically; return the path.

    ``metadata`` becomes the PNG's text chunks (e.g. ``Software``, and ``Description``
    holding the provenance block as JSON, docs/outputs.md).
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig = plot_campaign(data)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110, metadata=dict(metadata or {}))
    finally:
        plt.close(fig)
    return Path(path)
