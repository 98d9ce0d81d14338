"""The System contract: what a teleoperated system gives the shared rooms, and one registry.

A *system* (the 1-DOF teleoperator, the tube pair, the 5-DOF robot, or a user's own) is
served, simulated against a device and run from a file only through this contract; the
server (:mod:`flexteleop.runtime.server`), the simulated device
(:mod:`flexteleop.runtime.devices.sim_device`) and ``flexteleop run`` never name one.

A scenario names its system by its ``kind`` (``"1dof"``, ``"ctr"``, ``"ctr5"``, the
value of ``[scenario] kind``), or by ``package.module:Name`` for a system defined
outside the package. :func:`system_of` finds it:

* the registered :data:`SYSTEMS` entry of that name (the built-in systems register
  themselves when :mod:`flexteleop.systems` is imported, on the first lookup), or
* the object ``package.module:Name`` imports to (an instance, or a class called with no
  arguments), which must satisfy :class:`System`.

Each system supplies:

* :meth:`System.served_rate`: the rate it is served at, checked (before a port is bound);
* :meth:`System.loop_parts`: its plant, sensor and controller for a clock, with its
  :class:`SafetyBinding` (hold reference, hold command, limits, log columns) and the
  master's initial position (:class:`LoopParts`);
* :meth:`System.device_master`: the master a simulated device plays;
* :meth:`System.run`: a simulation of the scenario as :class:`RunOutputs` (columns,
  summary, plot, message) for ``flexteleop run``.

``docs/architecture.md`` says where a new system goes and how it registers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from flexteleop.core.interfaces import Array, Clock, MasterDevice
from flexteleop.core.registry import Registry, import_object
from flexteleop.core.reprs import short_repr
from flexteleop.errors import ParameterError, UnknownNameError

__all__ = [
    "MAX_SERVED_RATE_HZ",
    "SYSTEMS",
    "LoopParts",
    "RunOutputs",
    "SafetyBinding",
    "SafetyLimits",
    "System",
    "all_finite",
    "check_served_rate",
    "clip_norm",
    "system_of",
]

#: Highest rate a served loop is asked to keep, Hz (a 10 µs period): one Python tick
#: of the server (drain the socket, one controller step, one plant step, one reply)
#: takes longer than that on any machine, so a higher rate could never be honoured.
MAX_SERVED_RATE_HZ = 1e5


class SafetyLimits(Protocol):
    """The limits a :class:`SafetyBinding` enforces
    (:class:`~flexteleop.runtime.safety.SafetyConfig`)."""

    @property
    def max_master_force_N(self) -> float:
        """Norm limit of the force sent to the master, N."""
        ...

    @property
    def max_slave_force_N(self) -> float:
        """Limit of a slave actuator force, N."""
        ...

    @property
    def max_slave_speed_m_s(self) -> float:
        """Actuator speed beyond which a force that speeds it up is cut, m/s."""
        ...

    @property
    def max_joint_speed(self) -> tuple[float, float, float]:
        """Joint-target speed limits: two rotations (rad/s) and a translation (m/s)."""
        ...


class SafetyBinding(Protocol):
    """What the safety layer needs to know about one teleoperated system.

    The server's supervised controller calls :meth:`observe` every tick, runs the
    system's controller only while ENABLED and passes its command through
    :meth:`limit`; otherwise it sends :meth:`hold_command` towards the
    :meth:`hold_reference` taken when holding began.
    """

    def observe(self, reading: Any) -> None:
        """See every tick's reading (for backward-difference velocities)."""

    def hold_reference(self, reading: Any) -> Any:
        """The position to hold from now on."""

    def hold_command(self, reading: Any, reference: Any) -> Any:
        """Zero master force; the slave holds ``reference``."""

    def limit(self, command: Any) -> tuple[Any, bool, bool]:
        """``(command, force saturated, velocity saturated)``."""

    def columns(self) -> dict[str, int]:
        """Extra log columns (unit-suffixed name -> index) filled by :meth:`log_row`."""

    def log_row(self, row: Array, reading: Any, command: Any, plant: Any) -> None:
        """Fill this system's columns of one log row."""

    def tip(self, reading: Any) -> Array:
        """The measured tip as a 3-vector in the master's base frame, m."""


@short_repr
@dataclass
class LoopParts:
    """A scenario's parts for one clock (mutable: a test may wrap a part).

    Attributes
    ----------
    plant : Plant
        The slave (simulated in-process; a real robot could replace it).
    sensor : Sensor
        Reads the plant into what the controller may see.
    controller : TeleopController
        The scenario's controller at the clock's rate.
    binding : SafetyBinding
        Hold command and limits of the system.
    rate_hz : float
        The clock's rate, Hz.
    initial_position : ndarray, shape (3,)
        Master position reported until the first pose arrives, m.
    """

    plant: Any
    sensor: Any
    controller: Any
    binding: Any
    rate_hz: float
    initial_position: Array


@short_repr
@dataclass(frozen=True)
class RunOutputs:
    """What ``flexteleop run`` writes for one simulated scenario (nothing is written yet).

    Attributes
    ----------
    columns : mapping of str to ndarray
        Unit-suffixed columns of equal length, for the CSV and the NPZ.
    summary : dict
        The JSON summary (``scenario`` and ``kind`` first; JSON-ready values).
    png : bytes
        The plot.
    message : str
        One line for the terminal.
    npz_extra : mapping of str to ndarray
        Arrays only the NPZ holds (for example backbone snapshots).
    seed : int or None
        Seed of the run's random numbers (sensor noise), for the provenance block.
    """

    columns: Mapping[str, Any]
    summary: dict[str, Any]
    png: bytes
    message: str
    npz_extra: Mapping[str, Any] = field(default_factory=dict)
    seed: int | None = None


@runtime_checkable
class System(Protocol):
    """A teleoperated system as the shared rooms see it (module docstring).

    Attributes
    ----------
    name : str
        The scenario kind it serves (``[scenario] kind``).
    description : str
        One line for listings.
    """

    name: str
    description: str

    def served_rate(self, scenario: Any, rate_hz: float | None) -> float:
        """The rate ``scenario`` is served at, Hz: ``rate_hz`` if given, else its own.

        Raises
        ------
        ParameterError
            Naming ``rate_hz`` if there is no rate, or the scenario cannot run at it.
        """
        ...

    def loop_parts(self, scenario: Any, clock: Clock, limits: SafetyLimits) -> LoopParts:
        """The plant, sensor, controller and safety binding at ``1 / clock.period_s``."""
        ...

    def device_master(self, scenario: Any, time_source: Any) -> MasterDevice:
        """The master a simulated device plays (``time_source.now()``: device time, s)."""
        ...

    def run(self, scenario: Any, progress: Callable[[float], None] | None = None
            ) -> RunOutputs:
        """Simulate ``scenario`` and build its outputs (``progress(fraction)`` meanwhile).

        Raises
        ------
        SimulationDivergedError
            The run diverged or its health monitor stopped it.
        """
        ...


def _same_system(old: System, new: System) -> bool:
    # re-importing a module (a notebook, a test) builds a new, equal instance
    return type(old).__qualname__ == type(new).__qualname__ and (
        type(old).__module__ == type(new).__module__)


class _SystemRegistry(Registry[System]):
    def add(self, name: str, entry: System, description: str = "", *,
            same: Callable[[System, System], bool] | None = _same_system) -> System:
        """Register ``entry`` (a :class:`System`) under ``name``."""
        if not isinstance(entry, System):
            raise ParameterError("system", f"{entry!r} does not implement the System "
                                 "contract (flexteleop.core.system.System)")
        return super().add(name, entry, description or entry.description, same=same)


#: Scenario kind -> :class:`System`. The built-in systems register on first lookup.
SYSTEMS: Registry[System] = _SystemRegistry("system", ("flexteleop.systems",))


def system_of(scenario: Any) -> System:
    """The :class:`System` that serves ``scenario`` (by its ``kind``; module docstring).

    Raises
    ------
    UnknownNameError
        The kind is neither registered nor an importable ``package.module:Name``, or
        what it imports to is not a System.
    """
    kind = getattr(scenario, "kind", None)
    if not isinstance(kind, str) or not kind:
        raise UnknownNameError("system", repr(kind), SYSTEMS.names(),
                               "a scenario names its system by its kind")
    if ":" not in kind:
        if kind not in SYSTEMS:
            raise UnknownNameError("system", kind, SYSTEMS.names(),
                                   "or your own as package.module:Name")
        return SYSTEMS[kind]
    obj = import_object(kind, kind="system")
    if isinstance(obj, type):
        try:
            obj = obj()
        except Exception as exc:  # the user's class: anything it raises is named
            raise UnknownNameError("system", kind, [], f"{kind}() failed: "
                                   f"{type(exc).__name__}: {exc}") from exc
    if not isinstance(obj, System):
        raise UnknownNameError("system", kind, ["an object implementing "
                                                "flexteleop.core.system.System"])
    return obj


def check_served_rate(rate_hz: Any, name: str = "rate_hz") -> float:
    """``rate_hz`` as a float in ``(0, MAX_SERVED_RATE_HZ]``, Hz.

    Raises
    ------
    ParameterError
        Naming ``name`` (the option the user typed) for a rate that is not a finite
        number, not positive, or higher than :data:`MAX_SERVED_RATE_HZ`.
    """
    try:
        rate = float(rate_hz)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a number, got {rate_hz!r}") from None
    if not math.isfinite(rate) or rate <= 0:
        raise ParameterError(name, f"must be a finite rate > 0 Hz, got {rate_hz}")
    if rate > MAX_SERVED_RATE_HZ:
        raise ParameterError(name, f"{rate:g} Hz is beyond what a served loop can keep "
                             f"(at most {MAX_SERVED_RATE_HZ:g} Hz)")
    return rate


def all_finite(x: Any) -> bool:
    """Every number in ``x`` (a float, an array or a dataclass of them) is finite."""
    if type(x) is float:
        return math.isfinite(x)
    if is_dataclass(x) and not isinstance(x, type):
        return all(all_finite(getattr(x, f.name)) for f in fields(x))
    return bool(np.all(np.isfinite(np.asarray(x, dtype=np.float64))))


def clip_norm(f: Array, limit: float) -> tuple[Array, bool]:
    """``f`` scaled to norm ``limit`` if longer, and whether it was (any unit)."""
    n = float(np.linalg.norm(f))
    if n > limit:
        return f * (limit / n), True
    return f, False
