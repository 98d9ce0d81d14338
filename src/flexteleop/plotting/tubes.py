"""Drawing of the N-tube torsional model's figure ``tubes-torsion`` (docs/tubes.md).

Compute elsewhere (:mod:`flexteleop.figures.tubes_torsion`); these functions only draw,
in mm and rad, on given ``Axes``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes

__all__ = ["plot_relative_rotation", "plot_torsion_error"]

_MM = 1e3


def plot_torsion_error(rel_rotation_rad: Any, error_m: Any, extension_m: Any,
                       ax: Axes) -> Any:
    """Tip error of the torsion-free model (mm) against the pair's relative rotation.

    Parameters
    ----------
    rel_rotation_rad : array_like, shape (n,), rad
        α_2 − α_3 (relative rotation of the variable-curvature pair).
    error_m : array_like, shape (n,), m
        |tip (torsion-free) − tip (torsional)|.
    extension_m : array_like, shape (n,), m
        Extension of the inner tube beyond the pair (colour).
    ax : Axes

    Returns
    -------
    PathCollection
    """
    sc = ax.scatter(np.asarray(rel_rotation_rad), np.asarray(error_m) * _MM,
                    c=np.asarray(extension_m) * _MM, s=10, cmap="viridis")
    ax.figure.colorbar(sc, ax=ax, label="inner-tube extension [mm]")
    ax.set_xlabel("relative rotation of the outer pair α₂ − α₃ [rad]")
    ax.set_ylabel("tip error of the torsion-free model [mm]")
    ax.set_title("fig5 workspace: torsion-free vs torsional model")
    return sc


def plot_relative_rotation(d_alpha_up: Any, psi_up: Any, d_alpha_down: Any, psi_down: Any,
                           curve_d_alpha: Any, curve_psi: Any, ax: Axes) -> list[Any]:
    """Tip relative rotation ψ_L against actuator relative rotation Δα, with the snap.

    Parameters
    ----------
    d_alpha_up, psi_up : array_like, shape (n,), rad
        Sweep with increasing Δα (warm-started solver).
    d_alpha_down, psi_down : array_like, shape (m,), rad
        Sweep with decreasing Δα.
    curve_d_alpha, curve_psi : array_like, shape (k,), rad
        Closed-form curve (all branches).
    ax : Axes

    Returns
    -------
    list of Line2D
    """
    lines = [
        *ax.plot(curve_d_alpha, curve_psi, color="0.7", lw=3, label="closed form (all branches)"),
        *ax.plot(d_alpha_up, psi_up, ".", color="C0", ms=4, label="model, Δα increasing"),
        *ax.plot(d_alpha_down, psi_down, ".", color="C3", ms=4, label="model, Δα decreasing"),
    ]
    ax.set_xlabel("actuator relative rotation Δα [rad]")
    ax.set_ylabel("tip relative rotation ψ_L [rad]")
    ax.set_title("two-tube pair beyond the bifurcation: snap and hysteresis")
    ax.legend(loc="upper left", fontsize="small")
    return lines
