"""The 1-DOF loop specification: what is being simulated or analysed, validated once.

A :class:`LoopSpec` bundles the teleoperator parameters, the controller (a registered
name, a ``package.module:ClassName`` path or a class) and its timing (continuous, or
digital with a rate and a delay in whole samples), plus optionally the environment.
Simulation (:func:`~flexteleop.onedof.simulate.simulate_1dof`), the analysis functions
and campaigns take it, in the style of python-control's systems that carry their own
timebase. It is frozen and picklable, so it is also a campaign's unit of work.

Timing:

* :class:`Continuous` — the continuous-time controller; ``derivative`` says how the
  proposed law forms ``ḟm`` (docs/controllers-1dof.md): ``"exact"`` (measured
  accelerations) or ``"filtered"`` (a first-order filter of time constant ``tau_d_s``).
* :class:`Digital` — a controller sampled at ``rate_hz`` with a master–slave delay of
  ``delay_samples`` whole periods (``Digital.from_delay`` converts seconds, refusing a
  delay that is not a whole number of periods).

Options that do not apply are refused, never ignored: a derivative form for a digital
controller, or a filtered derivative for a controller whose law never differentiates
``fm``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from flexteleop._validation import check_nonnegative, check_positive
from flexteleop.errors import ParameterError, UnknownNameError
from flexteleop.onedof.controllers.base import (
    ControllerBase,
    resolve_controller_class,
)
from flexteleop.onedof.environment import Environment1DOF
from flexteleop.onedof.params import TeleoperatorParams

__all__ = ["Continuous", "Digital", "LoopSpec", "Timing", "delay_samples"]

DERIVATIVES: tuple[str, ...] = ("exact", "filtered")

_DEFAULT_TAU_D_S = 1e-3

#: Largest relative mismatch accepted between a delay and a whole number of periods.
_WHOLE_PERIOD_RTOL = 1e-9


def delay_samples(delay_s: float, rate_hz: float) -> int:
    """Number of whole controller periods in ``delay_s`` (the one conversion).

    Parameters
    ----------
    delay_s : float
        Communication delay, s (>= 0).
    rate_hz : float
        Controller rate, Hz (> 0).

    Raises
    ------
    ParameterError
        If ``delay_s`` is not a whole number of periods ``1/rate_hz``.

    Examples
    --------
    >>> delay_samples(0.002, 1000.0)
    2
    """
    delay_s = check_nonnegative("delay_s", delay_s)
    rate_hz = check_positive("rate_hz", rate_hz)
    n = delay_s * rate_hz
    k = round(n)
    if abs(n - k) > _WHOLE_PERIOD_RTOL * max(1.0, n):
        raise ParameterError(
            "delay_s",
            f"must be a whole number of controller periods (1/{rate_hz:g} s), "
            f"got {delay_s:g} s = {n:g} periods",
        )
    return int(k)


@dataclass(frozen=True)
class Continuous:
    """Continuous-time controller.

    Parameters
    ----------
    derivative : {"exact", "filtered"}
        How the proposed law forms ``ḟm``.
    tau_d_s : float
        Time constant of the filtered derivative, s (used only when ``"filtered"``).
    delay_s : float
        Master–slave communication delay, s. The frequency-domain analysis takes it
        exactly (``e^{−jωτ}``); the time simulation and the pole analysis need a digital
        controller for a delay and refuse it here.
    """

    derivative: Literal["exact", "filtered"] = "exact"
    tau_d_s: float = 1e-3
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.derivative not in DERIVATIVES:
            raise UnknownNameError("derivative", str(self.derivative), DERIVATIVES)
        object.__setattr__(self, "tau_d_s", check_positive("tau_d_s", self.tau_d_s))
        object.__setattr__(self, "delay_s", check_nonnegative("delay_s", self.delay_s))


@dataclass(frozen=True)
class Digital:
    """Sampled controller at ``rate_hz`` with a delay of ``delay_samples`` periods.

    Parameters
    ----------
    rate_hz : float
        Controller rate, Hz (> 0).
    delay_samples : int
        Master–slave communication delay, whole periods (>= 0).
    """

    rate_hz: float
    delay_samples: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate_hz", check_positive("rate_hz", self.rate_hz))
        n = self.delay_samples
        if isinstance(n, bool) or not isinstance(n, int | float) or n != int(n) or n < 0:
            raise ParameterError("delay_samples", f"must be an integer >= 0, got {n!r}")
        object.__setattr__(self, "delay_samples", int(n))

    @classmethod
    def from_delay(cls, rate_hz: float, delay_s: float = 0.0) -> Digital:
        """Build from a delay in seconds (a whole number of periods)."""
        return cls(check_positive("rate_hz", rate_hz), delay_samples(delay_s, rate_hz))

    @property
    def period_s(self) -> float:
        """Sampling period ``T = 1/rate_hz``, s."""
        return 1.0 / self.rate_hz

    @property
    def delay_s(self) -> float:
        """The delay in seconds, ``delay_samples · T``."""
        return self.delay_samples / self.rate_hz


Timing = Continuous | Digital


@dataclass(frozen=True)
class LoopSpec:
    """A 1-DOF teleoperator loop: parameters, controller, timing and environment.

    Parameters
    ----------
    params : TeleoperatorParams
        Master, slave and gains (SI, paper symbols). Default: the paper's values.
    controller : str or ControllerBase subclass
        ``"proposed"`` (default), ``"conventional"``, ``"feedforward"``, any registered
        name, a ``package.module:ClassName`` path or a class.
    timing : Continuous or Digital
        Default: continuous time with the exact ``ḟm``.
    environment : Environment1DOF, optional
        What the tip touches, for simulations (analyses take their own ``ke``).

    Raises
    ------
    ParameterError, UnknownNameError
        An unknown controller, a timing of the wrong type, or an option that does not
        apply to this controller.

    Examples
    --------
    >>> spec = LoopSpec.from_options(controller="proposed", rate_hz=1000.0, delay_s=0.002)
    >>> spec.timing
    Digital(rate_hz=1000.0, delay_samples=2)
    >>> spec.make_controller().period_s
    0.001
    """

    params: TeleoperatorParams = field(default_factory=TeleoperatorParams.paper)
    controller: str | type[ControllerBase] = "proposed"
    timing: Timing = field(default_factory=Continuous)
    environment: Environment1DOF | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.params, TeleoperatorParams):
            raise ParameterError("params", "must be TeleoperatorParams, got "
                                 f"{type(self.params).__name__}")
        if isinstance(self.controller, ControllerBase):
            raise ParameterError("controller", "give a name or a class; build a spec from an "
                                 "instance with LoopSpec.from_controller(instance, params)")
        cls = resolve_controller_class(self.controller)
        if not isinstance(self.timing, Continuous | Digital):
            raise ParameterError("timing", "must be Continuous(...) or Digital(...), got "
                                 f"{type(self.timing).__name__}")
        if (isinstance(self.timing, Continuous) and self.timing.derivative == "filtered"
                and not _differentiates_fm(cls)):
            raise ParameterError(
                "derivative", f"controller {cls.name!r} never differentiates fm, so a "
                "filtered derivative does not apply (use the default 'exact')")
        if self.environment is not None and not isinstance(self.environment, Environment1DOF):
            raise ParameterError("environment", "must be an Environment1DOF, got "
                                 f"{type(self.environment).__name__}")

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def from_options(
        cls,
        params: TeleoperatorParams | None = None,
        *,
        controller: str | type[ControllerBase] = "proposed",
        rate_hz: float | None = None,
        delay_s: float = 0.0,
        derivative: str | None = None,
        tau_d_s: float | None = None,
        environment: Environment1DOF | None = None,
    ) -> LoopSpec:
        """Build from the loose options the CLI and scenario files use.

        ``derivative`` and ``tau_d_s`` apply to continuous time only. ``delay_s`` is a
        whole number of periods when digital; in continuous time only the
        frequency-domain analysis takes it. Giving an option where it does not apply
        raises :class:`ParameterError` naming it (never silently ignored).
        """
        timing: Timing
        if rate_hz is None:
            if tau_d_s is not None and tau_d_s != _DEFAULT_TAU_D_S and derivative != "filtered":
                raise ParameterError("tau_d_s", "applies only with derivative='filtered'")
            timing = Continuous(derivative or "exact",  # type: ignore[arg-type]
                                1e-3 if tau_d_s is None else tau_d_s, delay_s)
        else:
            # The defaults carry no intent; any other value would be silently ignored.
            for name, value, default in (("derivative", derivative, "exact"),
                                         ("tau_d_s", tau_d_s, _DEFAULT_TAU_D_S)):
                if value is not None and value != default:
                    raise ParameterError(
                        name, "applies to the continuous-time controller only; a digital "
                        "controller forms every derivative by backward differences")
            timing = Digital.from_delay(rate_hz, delay_s)
        return cls(params if params is not None else TeleoperatorParams.paper(),
                   controller, timing, environment)

    @classmethod
    def from_controller(cls, instance: ControllerBase, params: TeleoperatorParams,
                        environment: Environment1DOF | None = None) -> LoopSpec:
        """A spec reproducing a built controller (its class, gains, ``kl`` and timing).

        Raises
        ------
        ParameterError
            If the controller's model ``kl`` differs from the plant's.
        """
        if not isinstance(instance, ControllerBase):
            raise ParameterError("controller", "must be a ControllerBase instance")
        if not math.isclose(instance.kl, params.slave.kl, rel_tol=1e-12):
            raise ParameterError("kl", f"the controller assumes kl = {instance.kl:g} N/m but "
                                 f"the plant has {params.slave.kl:g} N/m")
        timing: Timing = (Digital(instance.rate_hz, instance.delay_samples)
                          if instance.rate_hz is not None
                          else Continuous(instance.derivative,  # type: ignore[arg-type]
                                          instance.tau_d_s))
        params = dataclasses.replace(params, gains=instance.gains)
        return cls(params, type(instance), timing, environment)

    def replace(self, **changes: Any) -> LoopSpec:
        """A copy with fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_overrides(self, overrides: Mapping[str, float]) -> LoopSpec:
        """A copy with model/gain parameters overridden by their paper names."""
        return self.replace(params=self.params.with_overrides(overrides))

    # -- derived --------------------------------------------------------------------------
    @property
    def controller_class(self) -> type[ControllerBase]:
        """The controller class (resolved from the name)."""
        return resolve_controller_class(self.controller)

    @property
    def controller_name(self) -> str:
        """The controller's registry name (or its ``module:Class`` path)."""
        if isinstance(self.controller, str):
            return self.controller
        return self.controller.name

    @property
    def is_digital(self) -> bool:
        """True for a sampled controller."""
        return isinstance(self.timing, Digital)

    @property
    def rate_hz(self) -> float | None:
        """Controller rate, Hz, or None in continuous time."""
        return self.timing.rate_hz if isinstance(self.timing, Digital) else None

    @property
    def delay_samples(self) -> int:
        """Delay in whole periods (0 in continuous time)."""
        return self.timing.delay_samples if isinstance(self.timing, Digital) else 0

    @property
    def delay_s(self) -> float:
        """Master–slave delay, s."""
        return self.timing.delay_s

    @property
    def derivative(self) -> str:
        """``"exact"`` or ``"filtered"`` in continuous time; ``"exact"`` when digital."""
        return self.timing.derivative if isinstance(self.timing, Continuous) else "exact"

    @property
    def tau_d_s(self) -> float:
        """Filtered-derivative time constant, s (its default when it does not apply)."""
        return self.timing.tau_d_s if isinstance(self.timing, Continuous) else 1e-3

    def unpack(self) -> tuple[Any, float | None, float, Any, float]:
        """``(controller, rate_hz, delay_s, derivative, tau_d_s)``.

        The controller comes back as its registry name when it is registered (so that
        results carry a name), else as the class.
        """
        return (self._controller_key(), self.rate_hz, self.delay_s, self.derivative,
                self.tau_d_s)

    def _controller_key(self) -> str | type[ControllerBase]:
        from flexteleop.onedof.controllers.base import CONTROLLERS

        cls = self.controller_class
        return cls.name if CONTROLLERS.get(cls.name) is cls else cls

    def analysis_options(self) -> dict[str, Any]:
        """``controller, rate_hz, delay_s, derivative, tau_d_s`` as keywords."""
        return {"controller": self.controller, "rate_hz": self.rate_hz,
                "delay_s": self.delay_s, "derivative": self.derivative,
                "tau_d_s": self.tau_d_s}

    @staticmethod
    def check(spec: object) -> LoopSpec:
        """Return ``spec`` if it is a LoopSpec, else raise ParameterError naming it."""
        if not isinstance(spec, LoopSpec):
            raise ParameterError("spec", "must be a LoopSpec (e.g. LoopSpec.from_options("
                                 f"params, controller=...)), got {type(spec).__name__}")
        return spec

    def make_controller(self) -> ControllerBase:
        """A fresh controller built from the spec.

        Raises
        ------
        ParameterError
            A continuous-time delay: a controller object implements delays in samples.
        """
        if isinstance(self.timing, Continuous) and self.timing.delay_s > 0.0:
            raise ParameterError("delay_s", "a delay in the time domain needs a digital "
                                 "controller (give rate_hz); only the frequency-domain "
                                 "analysis takes a continuous-time delay")
        return self.controller_class.from_params(
            self.params, rate_hz=self.rate_hz, delay_samples=self.delay_samples,
            derivative=self.derivative, tau_d_s=self.tau_d_s)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-serialisable) describing the spec, for provenance."""
        cls = self.controller_class
        ctrl = (self.controller if isinstance(self.controller, str)
                else f"{cls.__module__}:{cls.__qualname__}")
        return {"params": self.params.as_dict(),
                "controller": ctrl, "timing": {"kind": type(self.timing).__name__.lower(),
                                               **dataclasses.asdict(self.timing)},
                "environment": repr(self.environment) if self.environment else None}


def _differentiates_fm(cls: type[ControllerBase]) -> bool:
    # The filtered derivative realises dfm; a law whose linear form has γ = 0 never uses it.
    import numpy as np

    class _G:
        kc1 = kc2 = kc3 = kc4 = kl = 1.0

    if cls.has_operator_form():
        return bool(np.any(np.asarray(cls.fm_derivative_gain(_G())) != 0.0))
    # No operator form: ask the law itself whether "filtered" adds a state.
    probe = cls.from_params(TeleoperatorParams.paper(), derivative="filtered")
    return probe.n_states != cls.from_params(TeleoperatorParams.paper()).n_states
