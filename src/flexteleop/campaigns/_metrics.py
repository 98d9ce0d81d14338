"""The metric registry of campaigns: named numbers taken from one run's result.

Each metric's name ends in its unit (``_m``, ``_s``, ``_N``, ``_N_per_m``; ``_1``
dimensionless; ``_bool`` a flag), as every table column of flexteleop does. A metric
is computed from a :class:`RunOutcome` (the built scenario, and its result, or the
divergence that stopped it). A value that is undefined for a run (a force ratio in
free space, any signal metric of a diverged run) is ``None``: an empty cell, never a
made-up number.

Stability by simulation (``stable_bool``) is decided from the time response: the run
finished without :class:`~flexteleop.errors.SimulationDivergedError`, the run-health
monitor of the CTR systems (:mod:`flexteleop.spatial.health`) did not stop it as
diverging or oscillating (``health_flagged_bool``; a limit cycle stays bounded and its
stopped series need not grow), and its velocity
envelope did not grow (``growth_ratio_1 <= GROWTH_LIMIT``, the largest speed in the last
quarter of the run over the largest in the second quarter). A mode growing by a factor
ρ per controller tick is seen when ``ρ^(n/4) > GROWTH_LIMIT`` (n ticks): at 2000 ticks,
for ρ > 1.0014. Closer to the boundary the verdict needs a longer run; the tick-map
spectral radius (``spectral_radius_1``) and the poles (``stable_poles_bool``) decide it
exactly for a linear environment.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["GROWTH_LIMIT", "METRICS", "CampaignResult", "Metric", "RunOutcome",
           "growth_ratio"]

#: ``growth_ratio_1`` above this means "unstable by simulation".
GROWTH_LIMIT: float = 2.0
_EPS_SPEED = 1e-12  # m/s: a run at rest has ratio 1, not 0/0


class CampaignResult(Protocol):
    """What the shared metrics read of a run's result: the result exports itself, so no
    metric asks which system produced it.

    Every time series has shape (n,), time first; ``t_s`` in s.
    """

    @property
    def t_s(self) -> Any: ...
    def speed_m_s(self) -> Any:
        """The speed whose envelope shows a growing mode, m/s."""
    def tracking_error_m(self) -> Any:
        """``|p − q|`` (the master against the tip), m."""
    def tip_force_norm_N(self) -> Any:
        """``|fe|``, N."""
    def health_flagged(self) -> bool:
        """A run-health monitor stopped the run (False where a system has none)."""


@dataclass(frozen=True)
class RunOutcome:
    """What a metric sees of one run.

    Attributes
    ----------
    kind : str
        The scenario kind (``[scenario] kind``).
    scenario : object
        The built scenario; ``settling_fraction`` (dimensionless) is read of it.
    result : CampaignResult or None
        None when the run diverged.
    diverged : str or None
        The divergence message, or None.
    """

    kind: str
    scenario: Any
    result: Any
    diverged: str | None = None


@dataclass(frozen=True)
class Metric:
    """A named metric: ``fn(outcome) -> value or None``; ``dtype`` is float or bool."""

    name: str
    kinds: tuple[str, ...]
    dtype: type
    description: str
    fn: Callable[[RunOutcome], Any]

    def __call__(self, outcome: RunOutcome) -> Any:
        """The value for ``outcome`` (None when undefined)."""
        if outcome.result is None and self.name not in _DEFINED_WHEN_DIVERGED:
            return None
        value = self.fn(outcome)
        if value is None:
            return None
        if self.dtype is bool:
            return bool(value)
        x = float(value)
        return None if math.isnan(x) else x


def growth_ratio(t: np.ndarray, speed: np.ndarray) -> float:
    """Largest ``speed`` over the last quarter of ``t`` over the largest over the
    second quarter (1 for a run at rest).

    Examples
    --------
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> round(growth_ratio(t, np.exp(4.0 * t)), 3)   # e^(4 (1 - 0.5))
    7.389
    """
    t0, t1 = float(t[0]), float(t[-1])
    q = (t - t0) / max(t1 - t0, 1e-300)
    second = speed[(q >= 0.25) & (q <= 0.5)]
    last = speed[q >= 0.75]
    if second.size == 0 or last.size == 0:
        return 1.0
    return float((np.max(last) + _EPS_SPEED) / (np.max(second) + _EPS_SPEED))


# -- every kind: read through CampaignResult -----------------------------------------------
def _growth(o: RunOutcome) -> float:
    r: CampaignResult = o.result
    return growth_ratio(r.t_s, r.speed_m_s())


def _flagged(o: RunOutcome) -> bool:
    r: CampaignResult = o.result
    return r.health_flagged()


def _stable(o: RunOutcome) -> bool:
    return o.diverged is None and not _flagged(o) and _growth(o) <= GROWTH_LIMIT


def _tracking(o: RunOutcome) -> np.ndarray:
    r: CampaignResult = o.result
    return np.asarray(r.tracking_error_m())


def _tip_force(o: RunOutcome) -> np.ndarray:
    r: CampaignResult = o.result
    return np.asarray(r.tip_force_norm_N())


# -- metrics of the results with steady_slopes() ------------------------------------------
def _felt(o: RunOutcome) -> float | None:
    r = o.result
    if np.ptp(r.fh_N[r.t_s >= 0.5 * r.t_s[-1]]) == 0.0:  # a held force: no slope to fit
        return None
    fd = r.steady_slopes()
    return None if fd is None else fd.operator_slope_N_per_m


def _env_slope(o: RunOutcome) -> float | None:
    fd = o.result.steady_slopes()
    return None if fd is None else fd.environment_slope_N_per_m


_BOTH = ("1dof", "ctr")
# The metrics that read only the common run record (times, master and tip positions,
# tip force) hold for every kind, the 5-DOF robot's included.
_ALL = ("1dof", "ctr", "ctr5")
_DEFINED_WHEN_DIVERGED = ("stable_bool", "diverged_bool", "stable_poles_bool", "contrast_1")

_LIST = [
    Metric("stable_bool", _ALL, bool,
           "stable by simulation: finished without divergence, not stopped by the run-health "
           "monitor (CTR kinds) and growth_ratio_1 <= 2", _stable),
    Metric("diverged_bool", _ALL, bool, "the run stopped with SimulationDivergedError",
           lambda o: o.diverged is not None),
    Metric("growth_ratio_1", _ALL, float,
           "max speed (1-DOF: |(ṗ, q̇2)|; CTR: tip speed) over the last quarter / "
           "over the second quarter of the run", _growth),
    Metric("tracking_rms_m", _ALL, float, "rms of |p - q| (1-DOF: p - q2) over the run",
           lambda o: float(np.sqrt(np.mean(_tracking(o) ** 2)))),
    Metric("tracking_max_m", _ALL, float, "max of |p - q| over the run",
           lambda o: float(np.max(_tracking(o)))),
    Metric("tracking_final_m", _ALL, float, "|p - q| at the end of the run",
           lambda o: float(_tracking(o)[-1])),
    Metric("max_tip_force_N", _ALL, float, "max of |fe| over the run",
           lambda o: float(np.max(_tip_force(o)))),
    Metric("final_tip_force_N", _ALL, float, "|fe| at the end of the run",
           lambda o: float(_tip_force(o)[-1])),
    # 1-DOF
    Metric("spectral_radius_1", ("1dof",), float,
           "largest |eig| of the simulator's closed-loop map over one grid step "
           "(SimulationResult.spectral_radius; > 1: unstable for a linear environment)",
           lambda o: o.result.spectral_radius),
    Metric("stable_poles_bool", ("1dof",), bool,
           "closed-loop poles stable (analysis.stability.closed_loop_poles; linear "
           "environments only, else empty)", lambda o: o.scenario.stable_poles()),
    Metric("felt_stiffness_N_per_m", ("1dof",), float,
           "least-squares slope of fh on p over the second half of the run "
           "(analysis.force_displacement)", _felt),
    Metric("environment_stiffness_N_per_m", ("1dof",), float,
           "least-squares slope of -fe on q2 over the second half of the run", _env_slope),
    Metric("force_ratio_1", _BOTH, float,
           "1-DOF: least-squares slope of fh on -fe over the second half of the run; "
           "CTR: |fs| / |fe| at the end (empty without contact force)",
           lambda o: o.result.force_ratio_1()),
    Metric("settling_time_s", _BOTH, float,
           "1-DOF: time after which |p - p_end| <= 2 % |p_end|; CTR: time after which "
           "|p - q| <= settling_fraction x step (inf: never)",
           lambda o: o.result.settling_time_s(o.scenario.settling_fraction)),
    Metric("contrast_1", ("1dof",), float,
           "felt-stiffness contrast of an inclusion twice as stiff as the environment, "
           "kt(2 ke) / kt(ke) - 1, closed-form steady state (analysis.steady_state)",
           lambda o: o.scenario.stiffness_contrast_1()),
    # CTR
    Metric("tip_settling_time_s", ("ctr",), float,
           "time after which |q - q_end| <= settling band (CtrRunMetrics)",
           lambda o: o.result.run_metrics(o.scenario.settling_fraction).tip_settling_time_s),
    Metric("final_master_force_N", ("ctr",), float, "|fs| at the end of the run",
           lambda o: o.result.run_metrics(o.scenario.settling_fraction).final_master_force_N),
    Metric("health_flagged_bool", ("ctr", "ctr5"), bool,
           "the run-health monitor stopped the run as diverging or oscillating "
           "(result.status != 'ok', flexteleop.spatial.health)", _flagged),
    Metric("saturated_ticks_1", ("ctr", "ctr5"), float, "ticks where qd was saturated",
           lambda o: float(np.sum(o.result.saturated))),
]

#: Metric name -> :class:`Metric`.
METRICS: dict[str, Metric] = {m.name: m for m in _LIST}
