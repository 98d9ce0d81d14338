"""The 1-DOF teleoperator plant: rigid master, eq. (2), and flexible slave, eq. (1).

State vector (this order everywhere in flexteleop, shape ``(6,)``)::

    x = [p, q1, q2, ṗ, q̇1, q̇2]        m, m, m, m/s, m/s, m/s   (positions first)

Input vector, shape ``(4,)``::

    w = [fm, fs, fh, fe]                N (signs: docs/conventions.md)

so that ``ẋ = A x + B w`` with

    m p̈ + c ṗ = fm + fh                                   eq. (2)
    m1 q̈1 + c1 q̇1 = −fl + fs,  fl = kl (q1 − q2)            eq. (1)
    m2 q̈2 + c2 q̇2 = fl + fe                               eq. (1)

A linear (or piecewise-linear) environment ``fe = −ke (q2 − s) − be q̇2`` can be folded
into the matrices with :meth:`Plant1DOF.with_environment`. This module holds the
equations only; the time loop lives in :mod:`flexteleop.onedof`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexteleop.core.types import FloatArray
from flexteleop.onedof.params import TeleoperatorParams

__all__ = ["INPUT_NAMES", "STATE_NAMES", "Plant1DOF"]  # index constants: P, Q1, Q2, DP, ...

#: Names of the plant state components, in order: positions, then velocities. This is
#: the one 1-DOF state order (docs/conventions.md); the linear models of
#: :mod:`flexteleop.onedof.linear` start with the same six.
STATE_NAMES: tuple[str, ...] = ("p_m", "q1_m", "q2_m", "v_m_s", "v1_m_s", "v2_m_s")
#: Names of the plant inputs, in order.
INPUT_NAMES: tuple[str, ...] = ("fm", "fs", "fh", "fe")

# Indices, for readability of the code that uses them.
P, Q1, Q2, DP, DQ1, DQ2 = range(6)
#: Positions and velocities within the state, as index arrays.
POSITIONS, VELOCITIES = (P, Q1, Q2), (DP, DQ1, DQ2)
FM, FS, FH, FE = range(4)


@dataclass(frozen=True)
class Plant1DOF:
    """Continuous-time state-space model of the master and flexible slave arms.

    Parameters
    ----------
    params : TeleoperatorParams
        Master and slave parameters (the gains are not used by the plant).

    Examples
    --------
    >>> plant = Plant1DOF(TeleoperatorParams.paper())
    >>> plant.A.shape, plant.B.shape
    ((6, 6), (6, 4))
    >>> float(plant.derivative(np.zeros(6), np.array([0.0, 0.0, 1.0, 0.0]))[3])  # p̈ = fh/m
    2.0
    """

    params: TeleoperatorParams

    @property
    def A(self) -> FloatArray:
        """State matrix, shape (6, 6), SI (1/s and 1/s²)."""
        ms, sl = self.params.master, self.params.slave
        a = np.zeros((6, 6))
        a[P, DP] = 1.0
        a[DP, DP] = -ms.c / ms.m  # eq. (2)
        a[Q1, DQ1] = 1.0
        a[DQ1, Q1] = -sl.kl / sl.m1  # eq. (1), −fl on the actuator
        a[DQ1, Q2] = sl.kl / sl.m1
        a[DQ1, DQ1] = -sl.c1 / sl.m1
        a[Q2, DQ2] = 1.0
        a[DQ2, Q1] = sl.kl / sl.m2  # eq. (1), +fl on the tip
        a[DQ2, Q2] = -sl.kl / sl.m2
        a[DQ2, DQ2] = -sl.c2 / sl.m2
        return a

    @property
    def B(self) -> FloatArray:
        """Input matrix for ``w = [fm, fs, fh, fe]``, shape (6, 4), 1/kg."""
        ms, sl = self.params.master, self.params.slave
        b = np.zeros((6, 4))
        b[DP, FM] = b[DP, FH] = 1.0 / ms.m
        b[DQ1, FS] = 1.0 / sl.m1
        b[DQ2, FE] = 1.0 / sl.m2
        return b

    def derivative(self, x: FloatArray, w: FloatArray) -> FloatArray:
        """``ẋ = A x + B w``.

        Parameters
        ----------
        x : ndarray, shape (6,) or (6, n)
            State ``[p, q1, q2, ṗ, q̇1, q̇2]``, m and m/s.
        w : ndarray, shape (4,) or (4, n)
            Inputs ``[fm, fs, fh, fe]``, N.

        Returns
        -------
        ndarray, shape like ``x``
            ``[ṗ, q̇1, q̇2, p̈, q̈1, q̈2]``, m/s and m/s².
        """
        return self.A @ x + self.B @ w

    def link_force(self, x: FloatArray) -> FloatArray | float:
        """``fl = kl (q1 − q2)``, eq. (1), N (on the tip; ``−fl`` on the actuator)."""
        return self.params.slave.kl * (x[Q1] - x[Q2])

    def with_environment(
        self, ke: float, be: float = 0.0, surface: float = 0.0
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Fold ``fe = −ke (q2 − surface) − be q̇2`` into the plant.

        Parameters
        ----------
        ke : float
            Environment stiffness, N/m.
        be : float
            Environment damping, N·s/m.
        surface : float
            Surface position (where ``fe = 0``), m.

        Returns
        -------
        A : ndarray, shape (6, 6)
            State matrix with the environment.
        B : ndarray, shape (6, 3)
            Input matrix for ``[fm, fs, fh]``.
        g : ndarray, shape (6,)
            Constant term from the surface offset, ``ke·surface/m2`` on ``q̈2``.
        """
        a = self.A.copy()
        m2 = self.params.slave.m2
        a[DQ2, Q2] -= ke / m2
        a[DQ2, DQ2] -= be / m2
        g = np.zeros(6)
        g[DQ2] = ke * surface / m2
        return a, self.B[:, :3].copy(), g
