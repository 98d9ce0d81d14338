"""The simulated haptic device: a master that speaks the CRTK/UDP protocol.

It runs in its own process (``flexteleop device sim``) and plays the master of a
scenario, as the scenario's System gives it
(:meth:`~flexteleop.core.system.System.device_master`): for the 1-DOF teleoperator the
master mass-damper of eq. (2) on the x axis pushed by the operator force ``fh(t)`` and
by the force the server sends; for the tube robots the scenario's master (an ideal
position source following its trajectory, whose force is felt, not obeyed, or the
3-axis mass-damper pushed by the operator).

Free-running (the default, as a real device): each device tick (its own wall clock,
default 1 kHz) reads the server's latest ``servo_cf`` (by ``seq``), sends
``measured_cp`` and ``measured_cv``, then advances the master one period with that
force held. Device time starts at its first tick.

Lock-step (``sync=True``, ``--sync``): the device advances its master one server period
per ``servo_cf`` reply received while the server is ENABLED, and answers each with its
new pose, so the master's and the slave's simulated times stay locked even when a loaded
machine cannot hold the rate (device time starts at the first ENABLED reply; the
master-to-slave channel has a one-period delay). Before that, and whenever no reply
comes for 10 ms, it re-sends its pose (so the server's watchdog sees it alive).

Either way it sends ``enable`` once its first pose is out (repeated every 50 ms, at most
20 times, while the server still says DISABLED, in case the server starts later) and
``disable`` at the end.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexteleop._validation import check_nonnegative, check_positive
from flexteleop.core.interfaces import Array
from flexteleop.core.reprs import short_repr
from flexteleop.core.system import System, check_served_rate, system_of
from flexteleop.runtime.clock import WallClock
from flexteleop.runtime.devices.crtk import (
    BadMessage,
    ServoReply,
    decode_servo_reply,
    encode_master_message,
    encode_state_command,
)

__all__ = ["DeviceRun", "SimDevice", "device_master"]

_STATE_CODE = {"DISABLED": 0, "ENABLED": 1, "PAUSED": 2, "FAULT": 3}


class _TickTime:
    """The device's simulated time: ``now() = k · h`` for the current tick ``k``."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self.k = 0

    def now(self) -> float:
        return self.k * self.period_s


def device_master(scenario: Any, time_source: Any, system: System | None = None) -> Any:
    """The master model of a scenario, ``read()``/``advance()``, from its System
    (:meth:`~flexteleop.core.system.System.device_master`).

    Parameters
    ----------
    scenario : object
        A scenario of any kind a System serves.
    time_source : object with ``now()``
        The device's time, s.
    system : System, optional
        Instead of the one the scenario's ``kind`` names.
    """
    sys_ = system if system is not None else system_of(scenario)
    return sys_.device_master(scenario, time_source)


@short_repr
@dataclass
class DeviceRun:
    """What the device did: per-tick columns and counters."""

    log: dict[str, Array]
    sent: int
    replies: int
    bad_replies: int
    final_state: str

    def summary(self) -> dict[str, Any]:
        """Ticks, datagrams sent, replies (and bad ones), the last state seen."""
        return {"ticks": int(self.log["t_s"].size), "sent": int(self.sent),
                "replies": int(self.replies), "bad_replies": int(self.bad_replies),
                "final_state": self.final_state}

    def save_csv(self, path: str | os.PathLike[str],
                 provenance: Mapping[str, Any] | None = None,
                 extra: Mapping[str, Any] | None = None) -> Path:
        """Write the log as ``path`` (CSV) and its JSON sidecar (same stem, ``.json``:
        :meth:`summary`, ``extra`` and the ``provenance`` block) as one group, the JSON
        last (:class:`~flexteleop.files.FileSet`; docs/outputs.md); returns the CSV's path."""
        from flexteleop.files import FileSet, csv_text, dumps_json

        csv_path = Path(path)
        json_path = csv_path.with_suffix(".json")
        side: dict[str, Any] = {**(extra or {}), **self.summary()}
        if provenance is not None:
            side["provenance"] = {**provenance, "files": [csv_path.name, json_path.name]}
        files = FileSet()
        files.add_text(csv_path, csv_text(self.log))
        files.add_text(json_path, dumps_json(side))
        files.commit()
        return csv_path


class SimDevice:
    """A simulated master device talking to ``flexteleop serve``.

    Parameters
    ----------
    scenario : object
        Whose master (and operator) to play (any kind a System serves).
    transport : object with ``poll``/``send``
        A :class:`~flexteleop.runtime.devices.udp.UdpEndpoint` bound to an ephemeral port.
    server : tuple
        The server's ``(host, port)``.
    rate_hz : float
        Device rate, Hz.
    duration_s : float
        s.
    enable : bool
        Send ``enable`` after the first pose.
    silent_after_s : float or None
        Stop sending anything after this time, s (to show the watchdog; free-running).
    sync : bool
        Lock-step with the server's replies (module docstring); ``rate_hz`` must then be
        the server's rate.
    max_wall_s : float or None
        Lock-step: give up after this much wall time, s (default ``10 duration + 30``).
    system : System, optional
        Instead of the one the scenario's ``kind`` names.
    """

    def __init__(self, scenario: Any, transport: Any, server: tuple[str, int], *,
                 rate_hz: float = 1000.0, duration_s: float = 1.0, enable: bool = True,
                 silent_after_s: float | None = None, sync: bool = False,
                 max_wall_s: float | None = None, system: System | None = None) -> None:
        self.rate_hz = check_served_rate(rate_hz)
        self.duration_s = check_positive("duration_s", duration_s)
        self.silent_after_s = (None if silent_after_s is None
                               else check_nonnegative("silent_after_s", silent_after_s))
        self.transport = transport
        self.server = server
        self.enable = bool(enable)
        self.time = _TickTime(1.0 / self.rate_hz)
        self.master = device_master(scenario, self.time, system)
        self.sync = bool(sync)
        self.max_wall_s = (10.0 * self.duration_s + 30.0 if max_wall_s is None
                           else check_positive("max_wall_s", max_wall_s))

    def _velocity(self, p: Array, p_prev: Array | None, h: float) -> Array:
        vel = getattr(self.master, "velocity", None)
        if vel is not None:
            v = vel()
            return np.array([v, 0.0, 0.0]) if np.ndim(v) == 0 else np.asarray(v, dtype=float)
        return np.zeros(3) if p_prev is None else (p - p_prev) / h

    def run(self, should_stop: Any = None) -> DeviceRun:
        """Run for ``duration_s`` of device time (or until ``should_stop()``)."""
        if self.sync:
            return self._run_sync(should_stop)
        h = 1.0 / self.rate_hz
        n = int(round(self.duration_s * self.rate_hz)) + 1
        p_log, f_log = np.zeros((n, 3)), np.zeros((n, 3))
        st_log = np.zeros(n)
        clock = WallClock(h)
        force = np.zeros(3)
        rx = _Replies()
        state = "DISABLED"
        seq = 0
        enables = 0
        p_prev: Array | None = None
        silent_k = (math.inf if self.silent_after_s is None
                    else round(self.silent_after_s * self.rate_hz))
        clock.start()
        k_done = 0
        try:
            for k in range(n):
                clock.wait_tick(k)
                self.time.k = k
                for rep in rx.fresh(self.transport):
                    force[:] = rep.force
                    state = rep.operating_state
                p = np.asarray(self.master.read().position, dtype=np.float64)
                if k < silent_k:
                    v = self._velocity(p, p_prev, h)
                    self.transport.send(encode_master_message(seq, k * h, p, v), self.server)
                    seq += 1
                    if self.enable and state == "DISABLED" and enables < 20 and k % 50 == 0:
                        self.transport.send(encode_state_command(seq, "enable"), self.server)
                        seq += 1
                        enables += 1
                p_log[k], f_log[k], st_log[k] = p, force, _STATE_CODE.get(state, 0)
                p_prev = p
                k_done = k + 1
                if k < n - 1:
                    self.master.advance(force.copy(), h)
                if should_stop is not None and should_stop():
                    break
        finally:
            clock.stop()
            if self.silent_after_s is None:
                self.transport.send(encode_state_command(seq, "disable"), self.server)
                seq += 1
        return DeviceRun(_device_log(k_done, h, p_log, f_log, st_log), seq, rx.replies, rx.bad,
                         state)

    def _run_sync(self, should_stop: Any) -> DeviceRun:
        import time

        h = 1.0 / self.rate_hz
        n = int(round(self.duration_s * self.rate_hz)) + 1
        p_log, f_log = np.zeros((n, 3)), np.zeros((n, 3))
        st_log = np.zeros(n)
        rx = _Replies()
        state = "DISABLED"
        seq = enables = 0
        k = 0
        p_prev: Array | None = None
        t_end = time.monotonic() + self.max_wall_s
        last_send = last_enable = -math.inf

        def send_pose() -> None:
            nonlocal seq, p_prev, last_send
            p = np.asarray(self.master.read().position, dtype=np.float64)
            v = self._velocity(p, p_prev, h)
            self.transport.send(encode_master_message(seq, k * h, p, v), self.server)
            seq += 1
            p_prev = p
            last_send = time.monotonic()

        send_pose()
        try:
            while k < n and time.monotonic() < t_end:
                if should_stop is not None and should_stop():
                    break
                if self.enable and state in ("DISABLED", "PAUSED") and enables < 20 and (
                        time.monotonic() - last_enable > 0.05):
                    self.transport.send(encode_state_command(seq, "enable"), self.server)
                    seq += 1
                    enables += 1
                    last_enable = time.monotonic()
                self.transport.wait(0.01)
                advanced = False
                for rep in rx.fresh(self.transport):
                    state = rep.operating_state
                    if state == "ENABLED" and k < n:
                        self.time.k = k
                        p = np.asarray(self.master.read().position, dtype=np.float64)
                        p_log[k], f_log[k], st_log[k] = p, rep.force, 1
                        self.master.advance(np.array(rep.force, dtype=np.float64), h)
                        k += 1
                        self.time.k = k
                        advanced = True
                if advanced or time.monotonic() - last_send > 0.01:
                    send_pose()
        finally:
            self.transport.send(encode_state_command(seq, "disable"), self.server)
            seq += 1
        return DeviceRun(_device_log(k, h, p_log, f_log, st_log), seq, rx.replies, rx.bad, state)


class _Replies:
    """The server's replies as a device reads them: decoded, counted (``replies``, and
    ``bad`` for those that fail to decode), stale sequence numbers skipped."""

    def __init__(self) -> None:
        self.last_seq = -1
        self.replies = 0
        self.bad = 0

    def fresh(self, transport: Any, max_datagrams: int = 64) -> Iterator[ServoReply]:
        """The replies waiting on ``transport`` newer than every one before (never blocks)."""
        for data, _ in transport.poll(max_datagrams):
            try:
                rep = decode_servo_reply(data)
            except BadMessage:
                self.bad += 1
                continue
            self.replies += 1
            if rep.seq > self.last_seq:
                self.last_seq = rep.seq
                yield rep


def _device_log(n: int, h: float, p_log: Any, f_log: Any, st_log: Any) -> dict[str, Any]:
    """The first ``n`` ticks of a device run as unit-suffixed columns (period ``h``, s)."""
    log: dict[str, Any] = {"t_s": np.arange(n, dtype=np.float64) * h}
    for i, ax in enumerate("xyz"):
        log[f"p_{ax}_m"] = p_log[:n, i]
    for i, ax in enumerate("xyz"):
        log[f"f_{ax}_N"] = f_log[:n, i]
    log["state_1"] = st_log[:n]
    return log
