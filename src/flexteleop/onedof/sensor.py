"""Sensors: the only bridge from the plant state to what a controller sees.

The controller receives a :class:`~flexteleop.onedof.controllers.Measurement` built here from
the plant state (and, in continuous time, its derivative for ideal accelerometers). No
force (``fh``, ``fe``, ``fl``) is ever put into a measurement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from flexteleop.onedof.controllers.base import Measurement

__all__ = ["measure", "measure_positions"]


def measure_positions(x: NDArray[np.float64]) -> Measurement:
    """Positions only (what a digital controller samples).

    Parameters
    ----------
    x : ndarray, shape (6,)
        Plant state ``[p, ṗ, q1, q̇1, q2, q̇2]``, m and m/s.
    """
    return Measurement(p=float(x[0]), q1=float(x[2]), q2=float(x[4]))


def measure(x: NDArray[np.float64], xdot: NDArray[np.float64] | None = None) -> Measurement:
    """Positions, velocities and (if ``xdot`` is given) accelerations.

    Parameters
    ----------
    x : ndarray, shape (6,)
        Plant state ``[p, ṗ, q1, q̇1, q2, q̇2]``, m and m/s.
    xdot : ndarray, shape (6,), optional
        Its time derivative (the accelerations are ``xdot[1], xdot[3], xdot[5]``), m/s².
    """
    acc: dict[str, float | None] = {"ddp": None, "ddq1": None, "ddq2": None}
    if xdot is not None:
        acc = {"ddp": float(xdot[1]), "ddq1": float(xdot[3]), "ddq2": float(xdot[5])}
    return Measurement(
        p=float(x[0]), q1=float(x[2]), q2=float(x[4]),
        dp=float(x[1]), dq1=float(x[3]), dq2=float(x[5]), **acc,
    )
