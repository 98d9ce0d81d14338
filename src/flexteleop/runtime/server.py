"""The teleoperation server: a scenario's controller and slave against a network master.

It serves any system through the :class:`~flexteleop.core.system.System` contract
(:func:`check_served`, :func:`build_system`): the system gives its plant, sensor,
controller and safety binding for the clock, and the server never knows which system it
serves. :func:`serve` runs the one loop (:func:`~flexteleop.runtime.run_loop`) with

* the master role played by :class:`NetworkMaster`: each tick it drains the UDP socket
  (never blocking), checks every datagram (:mod:`~flexteleop.runtime.devices.crtk`),
  applies ``state_command`` s, runs the watchdog, and replies ``servo_cf`` to the last
  valid sender;
* the controller wrapped in :class:`SupervisedController`: the scenario's controller
  runs only while ENABLED, its command limited; otherwise the master force is zero and
  the slave holds its position (:mod:`~flexteleop.runtime.safety`);
* the scenario's simulated slave in-process behind the plant Protocol (a real robot
  could replace it), wrapped so that a plant error is a ``plant`` fault and a safe stop;
* :class:`ServerLog` recording every tick into preallocated arrays.

Before the clock starts, the controller is reset and stepped once at rest (a warm-up:
its one-time costs would otherwise land on the first ENABLED tick).

"""

from __future__ import annotations

import math
import os
import signal
import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from flexteleop.core.interfaces import Array, Clock, MasterReading
from flexteleop.core.reprs import short_repr
from flexteleop.core.system import (
    LoopParts,
    SafetyBinding,
    System,
    all_finite,
    check_served_rate,
    system_of,
)
from flexteleop.errors import ParameterError
from flexteleop.runtime.clock import SimulatedClock, WallClock
from flexteleop.runtime.devices.crtk import (
    DROP_KINDS,
    BadMessage,
    SequenceTracker,
    decode_master_message,
    encode_servo_reply,
)
from flexteleop.runtime.loop import LoopResult, run_loop
from flexteleop.runtime.safety import OperatingState, OverrunMonitor, SafetyConfig, Supervisor

__all__ = [
    "NetworkMaster",
    "ServerLog",
    "ServerRun",
    "SupervisedController",
    "SystemBinding",
    "Transport",
    "build_system",
    "check_served",
    "serve",
    "summary",
]


class Transport(Protocol):
    """Datagrams in and out (a :class:`~flexteleop.runtime.devices.udp.UdpEndpoint`)."""

    def poll(self, max_datagrams: int = 64) -> list[tuple[bytes, Any]]: ...

    def send(self, data: bytes, address: Any) -> bool: ...


class NetworkMaster:
    """The master role over the network (CRTK over UDP JSON; ``docs/devices.md``).

    Parameters
    ----------
    transport : Transport
        The socket.
    supervisor : Supervisor
        Gets the ``state_command`` s and runs the watchdog.
    clock : Clock
        The loop's clock (``now()`` times the messages and the watchdog).
    initial_position : array_like, shape (3,)
        Reported until the first valid pose arrives, m.
    max_datagrams : int
        Most datagrams handled per tick.
    """

    def __init__(self, transport: Transport, supervisor: Supervisor, clock: Clock,
                 initial_position: Any = (0.0, 0.0, 0.0), *, max_datagrams: int = 64) -> None:
        self.transport = transport
        self.supervisor = supervisor
        self.clock = clock
        self.position = np.array(initial_position, dtype=np.float64).reshape(3)
        self.velocity = np.zeros(3)
        self.last_valid_t: float | None = None
        self.peer: Any = None
        self.seqs = SequenceTracker()
        self.received = 0
        self.accepted = 0
        self.dropped = dict.fromkeys(DROP_KINDS, 0)
        self.max_datagrams = int(max_datagrams)
        self.replies = 0
        self._k = 0

    def pose_fresh(self, now: float) -> bool:
        """A valid pose arrived less than the watchdog time ago."""
        return (self.last_valid_t is not None
                and now - self.last_valid_t <= self.supervisor.config.watchdog_s)

    def handle(self, data: bytes, sender: Any, now: float) -> None:
        """Check one datagram and act on it (bad ones are counted and dropped)."""
        self.received += 1
        try:
            msg = decode_master_message(data)
            self.seqs.check(sender, msg.seq)
        except BadMessage as exc:
            self.dropped[exc.kind] += 1
            return
        self.accepted += 1
        self.peer = sender
        if msg.position is not None:
            self.position[:] = msg.position
            self.last_valid_t = now
        if msg.velocity is not None:
            self.velocity[:] = msg.velocity
        if msg.state_command is not None:
            self.supervisor.command(now, msg.state_command, self.pose_fresh(now))

    def read(self) -> MasterReading:
        """Drain the socket, run the watchdog, report the latest pose (m)."""
        now = self.clock.now()
        for data, sender in self.transport.poll(self.max_datagrams):
            self.handle(data, sender, now)
        self.supervisor.check_watchdog(now, self.last_valid_t)
        return MasterReading(now, self.position.copy())

    def advance(self, force: Array, dt: float) -> None:
        """Reply ``servo_cf`` (N) and the operating state to the last valid sender."""
        self.send(force)

    def send(self, force: Any) -> None:
        """One reply (also used for the final one at a stop)."""
        if self.peer is not None:
            data = encode_servo_reply(self._k, self.clock.now(), force,
                                      self.supervisor.state.name)
            if self.transport.send(data, self.peer):
                self.replies += 1
        self._k += 1


#: The safety binding of a system (moved to :mod:`flexteleop.core.system`).
SystemBinding = SafetyBinding


class SupervisedController:
    """The scenario's controller, run only while ENABLED, its command limited.

    Parameters
    ----------
    inner : TeleopController
        The scenario's controller.
    binding : SystemBinding
        Hold command and limits of the system.
    supervisor : Supervisor
    clock : Clock
        Times the faults.
    """

    def __init__(self, inner: Any, binding: Any, supervisor: Supervisor, clock: Clock) -> None:
        self.inner = inner
        self.binding = binding
        self.supervisor = supervisor
        self.clock = clock
        self._hold: Any = None
        self.saturated_force = 0
        self.saturated_velocity = 0
        self.last_saturated = (False, False)

    def reset(self, reading: Any, master: MasterReading) -> None:
        """Hold where the slave starts."""
        self.binding.observe(reading)
        self._hold = self.binding.hold_reference(reading)

    def step(self, reading: Any, master: MasterReading) -> Any:
        """The controller's limited command while ENABLED, else the hold command."""
        b, sup = self.binding, self.supervisor
        if sup.state == OperatingState.ENABLED:
            b.observe(reading)
            try:
                if sup.needs_reset:
                    self.inner.reset(reading, master)
                    sup.needs_reset = False
                cmd = self.inner.step(reading, master)
                fx, fy, fz = (float(v) for v in cmd.master_force)
                if not (math.isfinite(fx) and math.isfinite(fy) and math.isfinite(fz)):
                    raise FloatingPointError("non-finite master force")
                if not all_finite(cmd.slave_command):
                    raise FloatingPointError("non-finite slave command")
            except Exception as exc:  # any controller failure is a FAULT, never a crash
                sup.fault(self.clock.now(), "controller", f"{type(exc).__name__}: {exc}")
            else:
                cmd, sat_f, sat_v = b.limit(cmd)
                self.saturated_force += sat_f
                self.saturated_velocity += sat_v
                self.last_saturated = (sat_f, sat_v)
                self._hold = None
                return cmd
        else:
            b.observe(reading)
        if self._hold is None:
            self._hold = b.hold_reference(reading)
        self.last_saturated = (False, False)
        return b.hold_command(reading, self._hold)


class _GuardedPlant:
    """The plant; an exception in ``advance`` is a ``plant`` fault and stops the run."""

    def __init__(self, plant: Any, supervisor: Supervisor, clock: Clock) -> None:
        self.plant = plant
        self.supervisor = supervisor
        self.clock = clock
        self.failed = False

    def __getattr__(self, name: str) -> Any:
        return getattr(self.plant, name)

    def advance(self, command: Any, dt: float) -> None:
        if self.failed:
            return
        try:
            self.plant.advance(command, dt)
        except Exception as exc:
            self.failed = True
            self.supervisor.fault(self.clock.now(), "plant", f"{type(exc).__name__}: {exc}")


class _GuardedSensor:
    """The sensor; an exception after the first reading is a ``sensor`` fault and a stop
    (the last good reading is used for that tick, so the slave is held)."""

    def __init__(self, sensor: Any, supervisor: Supervisor, clock: Clock) -> None:
        self.sensor = sensor
        self.supervisor = supervisor
        self.clock = clock
        self.last: Any = None
        self.failed = False

    def read(self, plant: Any) -> Any:
        inner = plant.plant if isinstance(plant, _GuardedPlant) else plant
        if self.failed:
            return self.last
        try:
            self.last = self.sensor.read(inner)
        except Exception as exc:
            if self.last is None:
                raise
            self.failed = True
            self.supervisor.fault(self.clock.now(), "sensor", f"{type(exc).__name__}: {exc}")
        return self.last


class ServerLog:
    """Every tick of a served run, in preallocated arrays (a loop Recorder).

    Columns (unit-suffixed): ``t_s`` (tick time), ``wall_s`` (wall time of the tick),
    ``state_1`` (:class:`~flexteleop.runtime.safety.OperatingState`), the master
    position ``p_{x,y,z}_m`` and force sent ``fm_{x,y,z}_N``, the measured tip
    ``q_{x,y,z}_m``, saturation flags, the messages received and accepted so far, and the
    system's own columns; :meth:`columns` adds ``lateness_s``, ``compute_s``, ``period_s``.
    """

    _BASE = ["t_s", "wall_s", "state_1", "p_x_m", "p_y_m", "p_z_m", "fm_x_N", "fm_y_N",
             "fm_z_N", "q_x_m", "q_y_m", "q_z_m", "force_saturated_bool",
             "velocity_saturated_bool", "received_1", "accepted_1"]

    def __init__(self, n_ticks: int, binding: Any, master: NetworkMaster,
                 controller: SupervisedController, supervisor: Supervisor,
                 clock: Clock) -> None:
        self.binding = binding
        self.extra = binding.columns()
        self.data = np.zeros((n_ticks, len(self._BASE)))
        self.sys = np.zeros((n_ticks, len(self.extra)))
        self.master = master
        self.controller = controller
        self.supervisor = supervisor
        self.clock = clock
        self.n = 0

    def record(self, k: int, t: float, master: MasterReading, reading: Any, command: Any,
               plant: Any) -> None:
        """Row ``k``."""
        row = self.data[k]
        row[0], row[1], row[2] = t, self.clock.now(), int(self.supervisor.state)
        row[3:6] = master.position
        row[6:9] = command.master_force
        row[9:12] = self.binding.tip(reading)
        sat_f, sat_v = self.controller.last_saturated
        row[12], row[13] = sat_f, sat_v
        row[14], row[15] = self.master.received, self.master.accepted
        self.binding.log_row(self.sys[k], reading, command, plant)
        self.n = k + 1

    def columns(self, loop: LoopResult | None = None) -> dict[str, Array]:
        """The log as columns (only the ticks that ran)."""
        n = self.n
        cols = {name: self.data[:n, i].copy() for i, name in enumerate(self._BASE)}
        for name, i in self.extra.items():
            cols[name] = self.sys[:n, i].copy()
        if loop is not None:
            m = min(n, loop.ticks)
            cols = {k: v[:m] for k, v in cols.items()}
            cols["lateness_s"] = loop.timing.lateness_s[:m]
            cols["compute_s"] = loop.timing.compute_s[:m]
            cols["period_s"] = loop.timing.period_s[:m]
        return cols


@short_repr
@dataclass
class ServerRun:
    """The outcome of :func:`serve`.

    Attributes
    ----------
    loop : LoopResult
    log : dict of str to ndarray
        Every tick (:class:`ServerLog` columns plus the timing), each shape (ticks,).
    summary : dict
        The ``--json`` summary (:func:`summary`).
    events : list of Event
        State changes, refusals and faults, with their times.
    stop_reason : str
        ``"duration"``, ``"signal"``, ``"plant"``, ``"sensor"`` or ``"disabled"``.
    """

    loop: LoopResult
    log: dict[str, Array]
    summary: dict[str, Any]
    events: list[Any] = field(default_factory=list)
    stop_reason: str = "duration"

    def save(self, out_dir: str | os.PathLike[str], name: str = "serve",
             provenance: Mapping[str, Any] | None = None) -> list[Path]:
        """Write ``<name>_log.csv``, ``<name>_log.npz``, ``<name>_events.csv`` and
        ``<name>_summary.json`` into ``out_dir`` as one group (:class:`~flexteleop.files.FileSet`:
        all four appear, or none; the summary last).

        ``provenance`` (:func:`flexteleop.files.provenance`, its ``files`` set to the four
        names) goes into the summary (key ``provenance``) and the NPZ (docs/outputs.md).
        """
        import csv
        import io

        from flexteleop.files import FileSet, csv_text, dumps_json, npz_bytes

        out = Path(out_dir)
        names = [f"{name}_log.csv", f"{name}_log.npz", f"{name}_events.csv",
                 f"{name}_summary.json"]
        prov = None if provenance is None else {**provenance, "files": names}
        summ = self.summary if prov is None else {**self.summary, "provenance": prov}
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n", quoting=csv.QUOTE_MINIMAL)
        w.writerow(("t_s", "kind", "detail"))
        for e in self.events:
            w.writerow((f"{e.t_s:.9g}", e.kind, e.detail))
        files = FileSet()
        files.add_text(out / names[0], csv_text(self.log))
        files.add_bytes(out / names[1], npz_bytes(self.log, prov))
        files.add_text(out / names[2], buf.getvalue())
        files.add_text(out / names[3], dumps_json(summ))
        return files.commit()


def _stats_us(x: Array) -> dict[str, float]:
    if x.size == 0:
        return {"p50": 0.0, "p99": 0.0, "max": 0.0}
    return {"p50": round(float(np.percentile(x, 50)) * 1e6, 3),
            "p99": round(float(np.percentile(x, 99)) * 1e6, 3),
            "max": round(float(np.max(x)) * 1e6, 3)}


def summary(loop: LoopResult, rate_hz: float, master: NetworkMaster, supervisor: Supervisor,
            controller: SupervisedController) -> dict[str, Any]:
    """The summary of the issue's contract (``flexteleop serve --json``).

    ``achieved_rate_hz`` is ``(ticks − 1)`` over the wall time from the first tick's start
    to the last one's; the periods exclude tick 0 (it has no predecessor). Beyond the
    contract: ``saturated`` (ticks with a force / velocity limit active) and
    ``messages.accepted``.
    """
    periods = loop.timing.period_s[1:]
    span = float(np.sum(periods))
    achieved = (periods.size / span) if span > 0 else 0.0
    return {
        "ticks": int(loop.ticks),
        "rate_hz": float(rate_hz),
        "achieved_rate_hz": round(achieved, 3),
        "period_us": _stats_us(periods),
        "compute_us": _stats_us(loop.timing.compute_s),
        "deadline_misses": int(loop.deadline_misses),
        "messages": {"received": int(master.received), "accepted": int(master.accepted),
                     "dropped": {k: int(v) for k, v in master.dropped.items()}},
        "faults": [{"t_s": round(float(e.t_s), 6), "cause": e.kind} for e in supervisor.faults],
        "state": supervisor.state.name,
        "saturated": {"force": int(controller.saturated_force),
                      "velocity": int(controller.saturated_velocity)},
    }


def check_served(scenario: Any, rate_hz: float | None = None, *,
                 system: System | None = None) -> tuple[System, float]:
    """The System that serves ``scenario`` and the rate it is served at, Hz, both checked
    (the CLI calls this before it binds a port).

    Parameters
    ----------
    scenario : object
        A scenario of any registered kind (:func:`flexteleop.scenarios.load_scenario`),
        or a user's object whose ``kind`` is ``package.module:Name`` of its System.
    rate_hz : float, optional
        Override of the scenario's rate, Hz.
    system : System, optional
        Serve with this System instead of the one the scenario's kind names.

    Raises
    ------
    ParameterError
        Naming ``rate_hz``: no rate, or one that is not finite, not positive, or above
        :data:`~flexteleop.core.system.MAX_SERVED_RATE_HZ`.
    UnknownNameError
        The scenario's kind names no System.
    """
    if rate_hz is not None:
        check_served_rate(rate_hz)
    sys_ = system if system is not None else system_of(scenario)
    return sys_, check_served_rate(sys_.served_rate(scenario, rate_hz))


def build_system(scenario: Any, clock_factory: Callable[[float], Clock], *,
                 rate_hz: float | None = None, config: SafetyConfig | None = None,
                 system: System | None = None) -> tuple[LoopParts, Clock]:
    """The served parts of a scenario, through its System (:func:`check_served`).

    Parameters
    ----------
    scenario : object
        A scenario of any registered kind.
    clock_factory : callable
        ``period_s -> Clock``.
    rate_hz : float, optional
        Override of the scenario's rate, Hz (needed for a continuous-time 1-DOF scenario).
    config : SafetyConfig, optional
    system : System, optional
        Instead of the one the scenario's kind names.

    Raises
    ------
    ParameterError
        No rate, or a bad one.
    """
    config = config if config is not None else SafetyConfig()
    sys_, rate = check_served(scenario, rate_hz, system=system)
    clock = clock_factory(1.0 / rate)
    return sys_.loop_parts(scenario, clock, config), clock


@contextmanager
def _stop_on_signals(flag: threading.Event) -> Iterator[None]:
    """SIGINT/SIGTERM set ``flag`` (main thread only; elsewhere nothing is installed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}

    def handler(signum: int, frame: Any) -> None:
        flag.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def serve(scenario: Any, transport: Transport, *, duration_s: float,
          rate_hz: float | None = None, config: SafetyConfig | None = None,
          clock: Clock | None = None, wall_clock: bool = True, cpu: int | None = None,
          realtime_priority: int | None = None, handle_signals: bool = True,
          should_stop: Callable[[], bool] | None = None,
          until_disabled: bool = False, stop_event: threading.Event | None = None,
          on_tick: Callable[[int], None] | None = None,
          system: System | None = None) -> ServerRun:
    """Serve a scenario's controller and slave to a network master for ``duration_s``.

    Parameters
    ----------
    scenario : object
        The teleoperator, of any kind a :class:`~flexteleop.core.system.System` serves
        (its master and operator are the device's business).
    transport : Transport
        The socket (``UdpEndpoint``), or any object with ``poll`` and ``send``.
    duration_s : float
        s of loop time; the run has ``round(duration_s · rate) + 1`` ticks.
    rate_hz : float, optional
        Override of the scenario's rate, Hz.
    config : SafetyConfig, optional
    clock : Clock, optional
        Default: a :class:`WallClock` (``wall_clock=True``) or a :class:`SimulatedClock`.
    cpu, realtime_priority : int, optional
        Passed to the :class:`WallClock` (applied where allowed).
    handle_signals : bool
        SIGINT/SIGTERM stop the loop safely (the log stays complete).
    stop_event : threading.Event, optional
        Set by the caller's own signal handlers (installed before the server starts):
        a safe stop, as for a signal.
    should_stop : callable, optional
        Also ends the run when it returns True.
    until_disabled : bool
        End the run when the master disables after having enabled.
    on_tick : callable, optional
        ``on_tick(k)`` after every tick.
    system : System, optional
        Serve with this System instead of the one the scenario's ``kind`` names.

    Returns
    -------
    ServerRun
    """
    from flexteleop._validation import check_positive

    duration = check_positive("duration_s", duration_s)
    config = config if config is not None else SafetyConfig()

    def factory(period: float) -> Clock:
        if clock is not None:
            if abs(clock.period_s - period) > 1e-12 * period:
                raise ParameterError("clock", f"period {clock.period_s} s != 1/rate {period} s")
            return clock
        if wall_clock:
            return WallClock(period, cpu=cpu, realtime_priority=realtime_priority)
        return SimulatedClock(period)

    parts, clk = build_system(scenario, factory, rate_hz=rate_hz, config=config,
                               system=system)
    _warm_up(parts)
    sup = Supervisor(config)
    master = NetworkMaster(transport, sup, clk, parts.initial_position)
    ctrl = SupervisedController(parts.controller, parts.binding, sup, clk)
    plant = _GuardedPlant(parts.plant, sup, clk)
    sensor = _GuardedSensor(parts.sensor, sup, clk)
    n = int(round(duration * parts.rate_hz)) + 1
    log = ServerLog(n, parts.binding, master, ctrl, sup, clk)
    monitor = OverrunMonitor(sup, 1.0 / parts.rate_hz)
    stop_flag = stop_event if stop_event is not None else threading.Event()
    reason = ["duration"]
    tick_counter = [0]

    def stop() -> bool:
        if on_tick is not None:
            on_tick(tick_counter[0])
        tick_counter[0] += 1
        if stop_flag.is_set():
            reason[0] = "signal"
            return True
        if plant.failed or sensor.failed:
            reason[0] = "plant" if plant.failed else "sensor"
            return True
        if until_disabled and sup.state == OperatingState.DISABLED and sup.ever_enabled:
            reason[0] = "disabled"
            return True
        return should_stop is not None and bool(should_stop())

    ctx = _stop_on_signals(stop_flag) if handle_signals else _nullcontext()
    with ctx:
        loop = run_loop(master=master, sensor=sensor, plant=plant,
                        controller=ctrl, clock=clk, n_ticks=n, recorder=log, monitor=monitor,
                        should_stop=stop)
    from flexteleop.runtime.safety import Event

    t_end = clk.now()
    sup.events.append(Event(t_end, "stop", reason[0]))
    # safe stop: the slave holds (it is not advanced again), the master gets zero force
    # and the final state
    if sup.state in (OperatingState.ENABLED, OperatingState.PAUSED):
        sup.command(t_end, "disable", True)
    master.send(np.zeros(3))
    cols = log.columns(loop)
    summ = {"scenario": str(getattr(scenario, "name", "")), "stop": reason[0],
            **summary(loop, parts.rate_hz, master, sup, ctrl)}
    return ServerRun(loop, cols, summ, list(sup.events), reason[0])


def _warm_up(system: LoopParts) -> None:
    """One controller reset and step at rest before the clock starts.

    The first step of a controller pays one-time costs (the CTR controller builds and
    compiles its rod model: tens of ms), which would otherwise be the first ENABLED
    tick's. The controller is reset again when the master enables.
    """
    reading = system.sensor.read(system.plant)
    master = MasterReading(0.0, system.initial_position.copy())
    try:
        system.controller.reset(reading, master)
        system.controller.step(reading, master)
    except Exception:  # a warm-up failure is not fatal: the served run reports faults
        pass


@contextmanager
def _nullcontext() -> Iterator[None]:
    yield

