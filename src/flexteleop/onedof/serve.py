"""The 1-DOF teleoperator as a :class:`~flexteleop.core.system.System` (kind ``"1dof"``).

What the shared rooms need from this system, in one place: the loop parts for a clock
(:mod:`flexteleop.onedof.tick`), the safety binding (:class:`OneDofBinding`), the master
a simulated device plays (eq. (2) pushed by the scenario's operator force) and the
outputs of ``flexteleop run`` (:meth:`OneDofSystem.run`). Registered in
:data:`~flexteleop.core.system.SYSTEMS` on import.

The 1-DOF teleoperator uses the x components of the master pose and force.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from flexteleop.core.interfaces import Array, Clock
from flexteleop.core.system import (
    SYSTEMS,
    LoopParts,
    RunOutputs,
    SafetyLimits,
    check_served_rate,
)
from flexteleop.errors import ParameterError
from flexteleop.onedof.tick import OneDofCommand

__all__ = ["OneDofBinding", "OneDofSystem"]


class OneDofBinding:
    """1-DOF safety: hold ``q1`` by a PD (``kc3``, ``kc4``) with the measured link force.

    ``fs = kl (q1 − q2) − kc3 (q1 − q1_hold) − kc4 q̇1``: the first term balances the
    link force on the actuator (eq. (1), from the measured positions), so the actuator
    comes to rest exactly at ``q1_hold`` whatever the environment does to the tip.

    Parameters
    ----------
    params : TeleoperatorParams
        ``kc3`` (N/m) and ``kc4`` (N·s/m) of the hold PD, ``kl`` (N/m) of the link.
    period_s : float
        s.
    config : SafetyLimits
        Force and speed limits (:class:`~flexteleop.runtime.safety.SafetyConfig`).
    """

    def __init__(self, params: Any, period_s: float, config: SafetyLimits) -> None:
        self.kc3 = float(params.gains.kc3)
        self.kc4 = float(params.gains.kc4)
        self.h = float(period_s)
        self.config = config
        self._q1_prev: float | None = None
        self._dq1 = 0.0
        self.kl = float(params.slave.kl)

    def observe(self, reading: Any) -> None:
        """Backward-difference actuator speed."""
        if self._q1_prev is not None:
            self._dq1 = (reading.q1 - self._q1_prev) / self.h
        self._q1_prev = reading.q1

    def hold_reference(self, reading: Any) -> float:
        """``q1`` now, m."""
        return float(reading.q1)

    def hold_command(self, reading: Any, reference: float) -> OneDofCommand:
        """``fs = kl (q1 − q2) − kc3 (q1 − q1_hold) − kc4 q̇1``, ``fm = 0``."""
        fs = (self.kl * (reading.q1 - reading.q2) - self.kc3 * (reading.q1 - reference)
              - self.kc4 * self._dq1)
        fs = max(-self.config.max_slave_force_N, min(self.config.max_slave_force_N, fs))
        return OneDofCommand(reading.t, 0.0, fs)

    def limit(self, command: Any) -> tuple[Any, bool, bool]:
        """Saturate ``|fm|``, ``|fs|``; cut ``fs`` that speeds the actuator past its limit."""
        c = self.config
        fm = max(-c.max_master_force_N, min(c.max_master_force_N, command.fm))
        fs = max(-c.max_slave_force_N, min(c.max_slave_force_N, command.fs))
        sat_f = fm != command.fm or fs != command.fs
        sat_v = abs(self._dq1) > c.max_slave_speed_m_s and fs * self._dq1 > 0.0
        if sat_v:
            fs = 0.0
        if sat_f or sat_v:
            command = OneDofCommand(command.t, fm, fs)
        return command, sat_f, sat_v

    def columns(self) -> dict[str, int]:
        """``q1_m, q2_m, fs_N, fe_N``."""
        return {"q1_m": 0, "q2_m": 1, "fs_N": 2, "fe_N": 3}

    def log_row(self, row: Array, reading: Any, command: Any, plant: Any) -> None:
        """Measured ``q1, q2``, the slave force and the true tissue force."""
        row[0], row[1], row[2] = reading.q1, reading.q2, command.fs
        fe = getattr(plant, "tip_force", None)
        row[3] = fe() if fe is not None else 0.0

    def tip(self, reading: Any) -> Array:
        """Measured tip as a 3-vector (x = q2), m."""
        return np.array([reading.q2, 0.0, 0.0])


def _run_summary(sc: Any, res: Any) -> dict[str, Any]:
    """The JSON summary of a 1-DOF ``flexteleop run`` (``docs/outputs.md``)."""
    law = sc.environment.contact_law()
    tissue = -res.fe_N
    return {
        "scenario": sc.name,
        "kind": "1dof",
        "description": sc.description,
        "source": sc.source,
        "controller": sc.controller,
        "rate_hz": sc.rate_hz,
        "delay_s": sc.delay_s,
        "derivative": sc.derivative,
        "environment": type(sc.environment).__name__,
        "operator": type(sc.operator).__name__,
        "duration_s": float(res.t_s[-1]),
        "n_samples": int(res.t_s.size),
        "n_steps": res.n_steps,
        "n_switch_intervals": res.n_switch_intervals,
        "n_events": res.n_events,
        "spectral_radius_1": res.spectral_radius,
        "message": res.message,
        "wall_time_s": res.wall_time_s,
        "final": {"p_m": res.p_m[-1], "q1_m": res.q1_m[-1], "q2_m": res.q2_m[-1],
                  "fh_N": res.fh_N[-1], "fe_N": res.fe_N[-1]},
        "max_tissue_force_N": float(np.max(tissue)),
        "max_penetration_m": float(np.max(res.q2_m - law.surface)),
        "params": sc.params.as_dict(),
    }


class OneDofSystem:
    """The 1-DOF teleoperator of Secs. II–III (:class:`~flexteleop.core.system.System`)."""

    name = "1dof"
    description = "1-DOF flexible teleoperator (Secs. II-III)"

    def served_rate(self, scenario: Any, rate_hz: float | None) -> float:
        """``rate_hz``, else the scenario's; a continuous-time scenario needs one, Hz."""
        rate = rate_hz if rate_hz is not None else scenario.rate_hz
        if rate is None:
            raise ParameterError("rate_hz", f"scenario {scenario.name!r} is continuous-time; "
                                 "give a rate (--rate-hz)")
        return check_served_rate(rate)

    def loop_parts(self, scenario: Any, clock: Clock, limits: SafetyLimits) -> LoopParts:
        """The scenario's controller made digital at the clock's rate (its delay in whole
        periods), the exact slave of eq. (1), a position sensor."""
        from flexteleop.onedof.spec import LoopSpec
        from flexteleop.onedof.tick import OneDofController, OneDofSensor, OneDofSlave

        rate = 1.0 / clock.period_s
        spec = LoopSpec.from_options(scenario.params, controller=scenario.controller,
                                     rate_hz=rate, delay_s=scenario.delay_s,
                                     environment=scenario.environment)
        return LoopParts(OneDofSlave(scenario.params, scenario.environment), OneDofSensor(clock),
                         OneDofController(spec.make_controller()),
                         OneDofBinding(scenario.params, clock.period_s, limits), rate,
                         np.zeros(3))

    def device_master(self, scenario: Any, time_source: Any) -> Any:
        """The master of eq. (2) on the x axis, pushed by the scenario's ``fh(t)``."""
        from flexteleop.onedof.tick import OneDofMaster

        return OneDofMaster(scenario.params, scenario.operator, time_source)

    def run(self, scenario: Any, progress: Callable[[float], None] | None = None
            ) -> RunOutputs:
        """:func:`~flexteleop.onedof.simulate_1dof`, its columns, summary and plot."""
        from flexteleop.plotting._axes import figure_png
        from flexteleop.plotting.onedof_teleop import plot_run

        res = scenario.run(progress=progress)
        title = f"{scenario.name}: {scenario.description}" if scenario.description else (
            scenario.name)
        msg = f"{res.message}; {res.n_steps} steps in {res.wall_time_s:.3g} s"
        return RunOutputs(res.to_columns(), _run_summary(scenario, res),
                          figure_png(plot_run(res, title=title)), msg)


SYSTEMS.add(OneDofSystem.name, OneDofSystem())
