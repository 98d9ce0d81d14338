"""The safety binding of a joint-driven tube robot served to a network master.

Both spatial systems (the tube pair, kind ``"ctr"``, and the N-tube robot, kind
``"ctr5"``) command their joints through the affine drive law of
:class:`~flexteleop.spatial.interfaces.JointCommand` and report a
:class:`~flexteleop.spatial.interfaces.ShapeReading`, so one binding holds and limits
either; only the joint count, the joint names and the per-joint speed limits differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flexteleop.core.interfaces import Array
from flexteleop.core.system import SafetyLimits, check_served_rate, clip_norm
from flexteleop.errors import ParameterError
from flexteleop.spatial.interfaces import CtrCommand, JointCommand

__all__ = ["JointBinding", "ScenarioRateSystem", "joint_speed_limits"]


class ScenarioRateSystem:
    """The served rate of a spatial system whose scenario always has one (``[controller]
    rate_hz``); the base of both spatial :class:`~flexteleop.core.system.System` classes."""

    def served_rate(self, scenario: Any, rate_hz: float | None) -> float:
        """``rate_hz``, else the scenario's ``[controller] rate_hz``, Hz."""
        return check_served_rate(scenario.rate_hz if rate_hz is None else rate_hz)


def joint_speed_limits(limits: SafetyLimits, rotations: Sequence[bool]) -> Array:
    """Per-joint target speed limit: ``max_joint_speed[0]`` rad/s for a rotation,
    ``max_joint_speed[2]`` m/s for a translation, shape (J,)."""
    rot, _, trans = limits.max_joint_speed
    return np.array([rot if r else trans for r in rotations], dtype=np.float64)


class JointBinding:
    """Hold the joints by the drive PD (``Kc3``, ``Kc4``); master-force and joint-speed limits.

    Parameters
    ----------
    kc3, kc4 : array_like, shape (J,)
        Diagonal of the hold PD: stiffness (N·m/rad, N/m) and damping (N·m·s/rad, N·s/m).
    max_speed : array_like, shape (J,)
        Joint-target speed limits, rad/s or m/s (:func:`joint_speed_limits`).
    period_s : float
        s.
    config : SafetyLimits
        ``max_master_force_N``.
    joint_columns : sequence of str
        Unit-suffixed log names of the J measured joints (``theta1_rad``, ``beta_1_m``...).
    """

    def __init__(self, kc3: ArrayLike, kc4: ArrayLike, max_speed: ArrayLike, period_s: float,
                 config: SafetyLimits, joint_columns: Sequence[str]) -> None:
        k3 = np.asarray(kc3, dtype=np.float64).reshape(-1)
        n = k3.size
        k4 = np.asarray(kc4, dtype=np.float64).reshape(-1)
        v = np.asarray(max_speed, dtype=np.float64).reshape(-1)
        if k4.size != n or v.size != n or len(joint_columns) != n:
            raise ParameterError("kc4", f"kc3, kc4, max_speed and joint_columns must all "
                                 f"have {n} entries")
        self.k = np.diag(k3)
        self.d = np.diag(k4)
        self.v = v
        self.h = float(period_s)
        self.config = config
        self.n_joints = n
        self._names = [*joint_columns, "fe_x_N", "fe_y_N", "fe_z_N"]
        self._prev_target: Array | None = None

    def observe(self, reading: Any) -> None:
        """Nothing to track."""

    def hold_reference(self, reading: Any) -> Array:
        """The measured joints now, rad and m."""
        return np.array(reading.joints, dtype=np.float64)

    def hold_command(self, reading: Any, reference: Array) -> CtrCommand:
        """Joint PD to ``reference`` at rest, zero master force."""
        self._prev_target = reference.copy()
        return CtrCommand(reading.t, np.zeros(3),
                          JointCommand(reference, np.zeros(self.n_joints), self.k, self.d),
                          np.array(reading.tip, dtype=np.float64))

    def limit(self, command: Any) -> tuple[Any, bool, bool]:
        """Saturate ``|fm|`` and the joint-target speed ``|θ̇d| <= max_speed``."""
        fm, sat_f = clip_norm(np.asarray(command.master_force, dtype=np.float64),
                              self.config.max_master_force_N)
        j = command.joints
        target, rate = j.theta_d, j.theta_dot_d
        sat_v = False
        if self._prev_target is not None:
            step = np.clip(target - self._prev_target, -self.v * self.h, self.v * self.h)
            new_target = self._prev_target + step
            new_rate = np.clip(rate, -self.v, self.v)
            sat_v = bool(np.any(new_target != target) or np.any(new_rate != rate))
            target, rate = new_target, new_rate
        self._prev_target = np.array(target, dtype=np.float64)
        if sat_f or sat_v:
            command = replace(command, master_force=fm,
                              joints=replace(j, theta_d=target, theta_dot_d=rate))
        return command, sat_f, sat_v

    def columns(self) -> dict[str, int]:
        """The measured joints and the true tissue force ``fe_{x,y,z}_N``."""
        return {n: i for i, n in enumerate(self._names)}

    def log_row(self, row: Array, reading: Any, command: Any, plant: Any) -> None:
        """Measured joints and the plant's tip force (zeros if it has none)."""
        n = self.n_joints
        row[0:n] = reading.joints
        fe = getattr(plant, "tip_force", None)
        row[n:n + 3] = fe() if fe is not None else 0.0

    def tip(self, reading: Any) -> Array:
        """Measured tip, m."""
        return np.asarray(reading.tip, dtype=np.float64)
