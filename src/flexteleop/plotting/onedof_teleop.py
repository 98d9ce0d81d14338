"""Drawing of the 1-DOF force–displacement figures (paper Figs. 3–4). Drawing only."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from flexteleop.onedof.analysis.force_displacement import ForceDisplacement

__all__ = ["plot_force_displacement", "plot_time_series"]


def plot_force_displacement(
    fd: ForceDisplacement, ax: Axes | None = None, *, kt_analytic_N_per_m: float | None = None,
    title: str | None = None,
) -> list[Any]:
    """Operator ``fh`` vs ``p`` over tissue force ``−fe`` vs ``q2``, in mm and N.

    The steady window is drawn solid, the discarded transient faint. Returns the artists.
    """
    if ax is None:
        ax = Figure(figsize=(6.4, 4.8)).add_subplot()
    s = fd.steady
    arts: list[Any] = []
    arts += ax.plot(fd.p_m[~s] * 1e3, fd.fh_N[~s], color="C0", lw=0.6, alpha=0.25)
    arts += ax.plot(fd.q2_m[~s] * 1e3, fd.tissue_force_N[~s], color="C3", lw=0.6, alpha=0.25)
    arts += ax.plot(fd.p_m[s] * 1e3, fd.fh_N[s], color="C0", lw=1.6,
                    label=f"operator: $f_h$ vs $p$ (slope {fd.operator_slope_N_per_m:.0f} N/m)")
    arts += ax.plot(fd.q2_m[s] * 1e3, fd.tissue_force_N[s], color="C3", lw=1.6, ls="--",
                    label="environment: force on tissue $-f_e$ vs $q_2$ "
                          f"(slope {fd.environment_slope_N_per_m:.0f} N/m)")
    if kt_analytic_N_per_m is not None:
        xmax = float(np.max(np.abs(fd.p_m[s]))) * 1e3
        x = np.array([-xmax, xmax])
        arts += ax.plot(x, kt_analytic_N_per_m * x * 1e-3, color="k", lw=0.8, ls=":",
                        label=f"static analytic $k_t$ = {kt_analytic_N_per_m:.0f} N/m")
    ax.set_xlabel("displacement $p$, $q_2$ [mm]")
    ax.set_ylabel("force $f_h$, $-f_e$ [N]")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return arts


def plot_time_series(result: Any, ax: Axes | None = None) -> list[Any]:
    """Positions of a run against time (mm vs s). Returns the artists."""
    if ax is None:
        ax = Figure().add_subplot()
    arts: list[Any] = []
    for name, label in (("p_m", "$p$"), ("q1_m", "$q_1$"), ("q2_m", "$q_2$")):
        arts += ax.plot(result.t_s, getattr(result, name) * 1e3, label=label, lw=1.0)
    ax.set_xlabel("time $t$ [s]")
    ax.set_ylabel("position [mm]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    return arts


def plot_run(result: Any, title: str | None = None) -> Figure:
    """Figure of one run: positions against time, and forces against displacement."""
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_t, ax_f = fig.subplots(1, 2)
    plot_time_series(result, ax_t)
    ax_f.plot(result.p_m * 1e3, result.fh_N, lw=1.0, label="operator: $f_h$ vs $p$")
    ax_f.plot(result.q2_m * 1e3, -result.fe_N, lw=1.0, ls="--",
              label="environment: force on tissue $-f_e$ vs $q_2$")
    ax_f.set_xlabel("displacement $p$, $q_2$ [mm]")
    ax_f.set_ylabel("force $f_h$, $-f_e$ [N]")
    ax_f.grid(True, lw=0.3)
    ax_f.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
