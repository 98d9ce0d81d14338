"""The data behind ``flexteleop campaign plot``: a metric over two axes, per panel.

:func:`campaign_plot_data` reads a results folder (``campaign.json`` and
``results.parquet``) and returns :class:`CampaignPlotData`; the drawing is
:func:`flexteleop.plotting.campaign.plot_campaign`. Axes other than x and y that take
several values make one panel per combination; repeats over seeds are averaged (a
cell is stable only if every seed's run is). With ``[plot] boundary =
"digital-stability"`` and the axes ``environment.ke`` and ``controller.rate_hz``, each
panel also carries the analytic boundary: the largest stable stiffness against the
rate from the closed-loop poles
(:func:`~flexteleop.onedof.analysis.stability.max_stable_stiffness`, the numbers of
``flexteleop analyze digital-stability``), for that panel's parameters. A boundary is
computed once: it is kept in ``DIR/boundary-cache.json`` under a hash of everything it
depends on (the panel's base scenario, the axis values, the flexteleop version), and a
later plot of the same folder reads it back.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexteleop.campaigns._spec import apply_overrides
from flexteleop.campaigns._table import RESULTS_PARQUET
from flexteleop.core.reprs import short_repr
from flexteleop.core.types import FloatArray
from flexteleop.errors import ParameterError

__all__ = ["CampaignPlotData", "Panel", "campaign_plot_data", "read_results"]

#: Rates (per decade of the y range) at which the analytic boundary is evaluated.
_BOUNDARY_POINTS = 12
_MAX_PANELS = 12


@short_repr
@dataclass(frozen=True)
class Panel:
    """One panel: the metric on the (x, y) grid for fixed values of the other axes.

    Attributes
    ----------
    title : str
        The other axes' values, ``key=value, ...`` (empty for a single panel).
    fixed : tuple of (str, value)
        Those values.
    x, y : ndarray, shape (nx,), (ny,)
        Distinct x and y values (numeric axes), or category positions 0..n-1.
    value : ndarray, shape (ny, nx)
        Seed-averaged metric (NaN where missing or undefined).
    stable : ndarray, shape (ny, nx)
        1.0 stable, 0.0 unstable, NaN unknown (no ``stable_bool`` metric, or missing).
    full_grid : bool
        Every (x, y) cell has a row.
    boundary_x, boundary_y : ndarray or None
        Analytic stability boundary (x, y pairs), if requested and defined.
    """

    title: str
    fixed: tuple[tuple[str, Any], ...]
    x: FloatArray
    y: FloatArray
    value: FloatArray
    stable: FloatArray
    full_grid: bool
    boundary_x: FloatArray | None = None
    boundary_y: FloatArray | None = None


@dataclass(frozen=True)
class CampaignPlotData:
    """Everything the campaign plot draws.

    Attributes
    ----------
    name : str
        Campaign name.
    metric, x, y : str
        Column plotted, and the axis keys on x and y.
    panels : list of Panel
    log_x, log_y : bool
    x_labels, y_labels : list of str or None
        Category labels of a non-numeric axis (its positions are 0..n-1).
    boundary : str or None
        Name of the analytic boundary drawn.
    n_rows : int
        Rows read.
    """

    name: str
    metric: str
    x: str
    y: str
    panels: list[Panel]
    log_x: bool
    log_y: bool
    x_labels: list[str] | None = None
    y_labels: list[str] | None = None
    boundary: str | None = None
    n_rows: int = 0
    notes: list[str] = field(default_factory=list)


def read_results(directory: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``campaign.json`` and the rows of ``results.parquet`` of a results folder.

    Raises
    ------
    ParameterError
        If the folder holds no campaign results.
    """
    import pyarrow.parquet as pq

    d = Path(directory)
    meta_path, table = d / "campaign.json", d / RESULTS_PARQUET
    if not meta_path.is_file() or not table.is_file():
        raise ParameterError("directory", f"{d} holds no campaign results "
                             f"(campaign.json and {RESULTS_PARQUET})")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    return meta, pq.read_table(table).to_pylist()


def _numeric(values: list[Any]) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def _key(v: Any) -> Any:
    return json.dumps(v, sort_keys=True) if isinstance(v, list | dict) else v


def campaign_plot_data(directory: str | Path, *, metric: str | None = None,
                       x: str | None = None, y: str | None = None,
                       progress: Callable[[int, int], object] | None = None
                       ) -> CampaignPlotData:
    """Collect a metric over two axes from a results folder (module docstring).

    Parameters
    ----------
    directory : path
        A folder written by :func:`~flexteleop.campaigns.run_campaign`.
    metric : str, optional
        Metric column; default the campaign's ``[plot] metric``, else ``stable_bool``
        if collected, else the first metric.
    x, y : str, optional
        Axis keys; default ``[plot] x`` / ``y``, else the first two axes.
    progress : callable(done, total), optional
        Called as the panels' analytic boundaries are evaluated (rates done, of all).

    Raises
    ------
    ParameterError
        Unknown metric or axis, fewer than two axes, an empty table.
    """
    meta, rows = read_results(directory)
    axes = [a["key"] for a in meta["axes"]]
    plot = meta.get("plot", {})
    metrics = meta["metrics"]
    metric = metric or plot.get("metric") or (
        "stable_bool" if "stable_bool" in metrics else metrics[0])
    if metric not in metrics:
        raise ParameterError("metric", f"unknown metric {metric!r} (known: {', '.join(metrics)})")
    if len(axes) < 2 and (x is None or y is None):
        raise ParameterError("x", "a campaign plot needs two axes; this campaign has "
                             f"{len(axes)}")
    x = x or plot.get("x") or axes[0]
    y = y or plot.get("y") or next(a for a in axes if a != x)
    for name, key in (("x", x), ("y", y)):
        if key not in axes:
            raise ParameterError(name, f"unknown axis {key!r} (known: {', '.join(axes)})")
    if x == y:
        raise ParameterError("y", "must differ from x")
    if not rows:
        raise ParameterError("directory", "the results table is empty")
    by_key = {a["key"]: a for a in meta["axes"]}
    others = [a for a in axes if a not in (x, y)
              and len({_key(r[a]) for r in rows}) > 1]

    def positions(key: str) -> tuple[list[Any], list[str] | None]:
        raw = list(by_key[key]["values"])
        present = {_key(r[key]) for r in rows}
        vals = [v for v in raw if _key(_cell(v)) in present]
        if _numeric(vals):
            return sorted(vals), None
        return vals, [json.dumps(v) if isinstance(v, list | dict) else str(v) for v in vals]

    xs, x_labels = positions(x)
    ys, y_labels = positions(y)
    xi = {_key(_cell(v)): i for i, v in enumerate(xs)}
    yi = {_key(_cell(v)): i for i, v in enumerate(ys)}
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[tuple(_key(r[o]) for o in others)].append(r)
    if len(groups) > _MAX_PANELS:
        raise ParameterError("x", f"{len(groups)} panels (other axes {', '.join(others)} "
                             f"vary); at most {_MAX_PANELS}: choose x and y among them")
    boundary = plot.get("boundary")
    if boundary and {x, y} != {"environment.ke", "controller.rate_hz"}:
        boundary = None
    panels = []
    def order(g: tuple[Any, ...]) -> list[tuple[int, float, str]]:
        return [(0, float(v), "") if _numeric([v]) else (1, 0.0, str(v)) for v in g]

    cache = _BoundaryCache(Path(directory), progress)
    if boundary == "digital-stability":
        for gkey in groups:
            cache.plan(meta, tuple(zip(others, gkey, strict=True)), x, xs, ys)
    for gkey in sorted(groups, key=order):
        grp = groups[gkey]
        acc: dict[tuple[int, int], list[float]] = defaultdict(list)
        stab: dict[tuple[int, int], list[bool]] = defaultdict(list)
        for r in grp:
            cell = (yi[_key(r[y])], xi[_key(r[x])])
            v = r.get(metric)
            if v is not None and not (isinstance(v, float) and math.isnan(v)):
                acc[cell].append(float(v))
            s = r.get("stable_bool")
            if s is not None:
                stab[cell].append(bool(s))
        value = np.full((len(ys), len(xs)), np.nan)
        stable = np.full((len(ys), len(xs)), np.nan)
        for cell, vals in acc.items():
            value[cell] = float(np.mean(vals))
        for cell, flags in stab.items():
            stable[cell] = 1.0 if all(flags) else 0.0
        seen = {(yi[_key(r[y])], xi[_key(r[x])]) for r in grp}
        fixed = tuple(zip(others, gkey, strict=True))
        title = ", ".join(f"{k}={v}" for k, v in fixed)
        bx = by = None
        if boundary == "digital-stability":
            bx, by = cache.get(fixed, x)
        panels.append(Panel(title, fixed, _pos(xs, x_labels), _pos(ys, y_labels), value,
                            stable, len(seen) == len(xs) * len(ys), bx, by))
    def log_scale(key: str, which: str, labels: list[str] | None, vals: list[Any]) -> bool:
        # [plot] log_x / log_y belong to [plot] x / y; another axis uses its own range
        # form; a log scale needs positive values.
        given = plot.get(f"log_{which}") if plot.get(which) == key else None
        wanted = by_key[key]["log"] if given is None else given
        return bool(wanted) and labels is None and all(float(v) > 0 for v in vals)

    cache.save()
    return CampaignPlotData(meta["name"], metric, x, y, panels,
                            log_scale(x, "x", x_labels, xs), log_scale(y, "y", y_labels, ys),
                            x_labels, y_labels, boundary, len(rows))


def _cell(v: Any) -> Any:
    return json.dumps(v, sort_keys=True) if isinstance(v, list | dict | tuple) else v


def _pos(vals: list[Any], labels: list[str] | None) -> FloatArray:
    if labels is not None:
        return np.arange(len(vals), dtype=np.float64)
    return np.asarray(vals, dtype=np.float64)


#: File of a results folder that keeps the analytic boundaries already computed.
BOUNDARY_CACHE = "boundary-cache.json"


class _BoundaryCache:
    """The boundaries of one plot: read from, and added to, ``DIR/boundary-cache.json``.

    :meth:`plan` takes every panel first, so that progress can count the rates still to
    compute; :meth:`get` then gives each panel's boundary.
    """

    def __init__(self, directory: Path,
                 progress: Callable[[int, int], object] | None) -> None:
        self.path = directory / BOUNDARY_CACHE
        self.progress = progress
        self.done = self.total = 0
        self.dirty = False
        self.planned: dict[Any, tuple[str, Any, FloatArray, tuple[float, float]]] = {}
        try:
            self.entries: dict[str, Any] = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):  # none yet, or unreadable: compute again
            self.entries = {}
        if not isinstance(self.entries, dict):
            self.entries = {}

    def plan(self, meta: dict[str, Any], fixed: tuple[tuple[str, Any], ...], x: str,
             xs: list[Any], ys: list[Any]) -> None:
        """Note a panel's boundary (its key; its rates count as work unless kept)."""
        from flexteleop import __version__

        sc, data, rates, ke_range = _boundary_inputs(meta, fixed, x, xs, ys)
        key = hashlib.sha256(json.dumps(
            {"base": data, "rates": rates.tolist(), "ke_range": ke_range,
             "source": meta.get("scenario_source"), "base_dir": meta.get("base_dir"),
             "version": __version__}, sort_keys=True).encode("utf-8")).hexdigest()[:24]
        self.planned[fixed] = (key, sc, rates, ke_range)
        if not self._kept(key, rates.size):
            self.total += rates.size

    def _kept(self, key: str, n: int) -> bool:
        kept = self.entries.get(key)
        return isinstance(kept, list) and len(kept) == n

    def get(self, fixed: tuple[tuple[str, Any], ...], x: str
            ) -> tuple[FloatArray, FloatArray]:
        """The panel's boundary (x, y order), computed unless kept."""
        key, sc, rates, ke_range = self.planned[fixed]
        if self._kept(key, rates.size):
            ke_max = np.array([np.nan if v is None else float(v) for v in self.entries[key]])
        else:
            ke_max = _ke_max(sc, rates, ke_range, self._tick)
            self.entries[key] = [float(v) if math.isfinite(v) else None for v in ke_max]
            self.dirty = True
        if x == "environment.ke":
            return ke_max, rates
        return rates, ke_max

    def _tick(self) -> None:
        self.done += 1
        if self.progress is not None:
            self.progress(self.done, self.total)

    def save(self) -> None:
        """Write the cache back if it grew (a read-only folder just keeps no cache)."""
        if not self.dirty:
            return
        from flexteleop.files import write_json

        try:
            write_json(self.path, self.entries)
        except OSError:
            pass


def _boundary_inputs(meta: dict[str, Any], fixed: tuple[tuple[str, Any], ...], x: str,
                     xs: list[Any], ys: list[Any]
                     ) -> tuple[Any, dict[str, Any], FloatArray, tuple[float, float]]:
    """The panel's scenario and its data, the rates (Hz) and the stiffness range (N/m)
    scanned."""
    from flexteleop.scenarios import parse_scenario

    rate_vals = ys if x == "environment.ke" else xs
    ke_vals = xs if x == "environment.ke" else ys
    lo_r, hi_r = float(min(rate_vals)), float(max(rate_vals))
    ke_range = (float(min(ke_vals)) / 10.0, float(max(ke_vals)) * 10.0)
    data = apply_overrides(meta["base"], [(k, json.loads(v) if isinstance(v, str) and
                                           v[:1] in "[{" else v) for k, v in fixed])
    data = apply_overrides(data, [("controller.rate_hz", lo_r)])
    sc = parse_scenario(data, meta.get("scenario_source", "<campaign>"), meta.get("base_dir"),
                        kind="1dof")
    if sc.delay_s > 0:  # a delay must be a whole number of periods: rates n / delay
        n_lo = max(1, math.ceil(lo_r * sc.delay_s - 1e-9))
        n_hi = math.floor(hi_r * sc.delay_s + 1e-9)
        rates = np.arange(n_lo, n_hi + 1, dtype=np.float64) / sc.delay_s
    else:
        n = max(2, int(math.ceil(_BOUNDARY_POINTS * max(math.log10(hi_r / lo_r), 0.2))))
        rates = np.geomspace(lo_r, hi_r, n) if hi_r > lo_r else np.array([lo_r])
    return sc, data, rates, ke_range


def _ke_max(sc: Any, rates: FloatArray, ke_range: tuple[float, float],
            tick: Callable[[], None]) -> FloatArray:
    """Largest stable ke (N/m) at each rate; NaN where none (clipped to the scan)."""
    from flexteleop.onedof.analysis.stability import max_stable_stiffness

    ke_max = np.empty(rates.size)
    for i, r in enumerate(rates):
        try:
            ke_max[i] = max_stable_stiffness(
                dataclasses.replace(sc, rate_hz=float(r)).spec,
                be=sc.environment.contact_law().be, ke_range=ke_range, n_scan=41,
                rtol=1e-3)
        except ParameterError:  # the delay is not a whole number of periods at this rate
            ke_max[i] = np.nan
        tick()
    # 0: unstable from the softest stiffness; inf: stable beyond the scan (clip to plot)
    return np.where(ke_max <= 0.0, np.nan, np.minimum(ke_max, ke_range[1]))
