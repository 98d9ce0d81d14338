"""Benchmark suite ``runtime``: the real-time loop against ``device sim`` in another process.

For each configuration the server runs in this process on a
:class:`~flexteleop.runtime.WallClock` (``flexteleop serve``'s code) and
``flexteleop device sim`` runs free (its own wall clock, as a real device) in a
subprocess over 127.0.0.1:

* ``ctr 1 kHz``: the CTR tube-pair teleoperator of ``fig11`` (proposed controller, the
  simulated slave in-process: its rod solve costs most of the tick);
* ``1dof 1 kHz`` and ``1dof 5.3 kHz``: the 1-DOF proposed controller of
  ``teleop_1khz`` (its gains; the paper's are unstable with a network delay at 5.3 kHz,
  which is their stability limit without one).

The figures are over the ENABLED ticks: the mean rate, the period's p50/p99/max, the
computation time, the deadline misses (ticks whose work ended after the next was due).
The issue's goals, for the CTR at 1 kHz: mean rate within 0.05 % of 1 kHz, period p99
within ±100 µs of 1 ms, worst period under 2 ms, zero misses (``target_s`` of the rows).

Each configuration runs ``FLEXTELEOP_RUNTIME_BENCH_S`` seconds of device time (default
2 s, so that ``flexteleop bench`` stays short; the goal run is
``FLEXTELEOP_RUNTIME_BENCH_S=60 flexteleop bench runtime``). The server asks for
``SCHED_FIFO`` at priority ``FLEXTELEOP_RUNTIME_BENCH_RT_PRIORITY`` if that is set (where
the OS allows it; on a shared machine it takes a core from the others). ``repeats`` is
not used. The ENABLED ticks include the first ones after the enable, which pay the
controller's restart (the CTR controller rebuilds its rod model cold: a few ms).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from flexteleop.bench.registry import BenchRow, register_suite
from flexteleop.errors import ParameterError

__all__ = ["RuntimeFigures", "measure_runtime", "suite"]

ENV_DURATION = "FLEXTELEOP_RUNTIME_BENCH_S"
ENV_RT_PRIORITY = "FLEXTELEOP_RUNTIME_BENCH_RT_PRIORITY"
_CONFIGS: tuple[tuple[str, str, float], ...] = (
    ("ctr 1 kHz", "fig11", 1000.0),
    ("1dof 1 kHz", "teleop_1khz", 1000.0),
    ("1dof 5.3 kHz", "teleop_1khz", 5300.0),
)


@dataclass(frozen=True)
class RuntimeFigures:
    """Timing of the ENABLED ticks of one served run (s unless named otherwise)."""

    label: str
    rate_hz: float
    ticks: int
    achieved_rate_hz: float
    period_p50_s: float
    period_p99_s: float
    period_max_s: float
    compute_p50_s: float
    compute_p99_s: float
    deadline_misses: int
    messages_received: int
    messages_dropped: int
    faults: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


def measure_runtime(label: str, scenario: str, rate_hz: float, duration_s: float, *,
                    realtime_priority: int | None = None) -> RuntimeFigures:
    """Serve ``scenario`` at ``rate_hz`` to a ``device sim`` subprocess for ``duration_s``.

    Raises
    ------
    ParameterError
        The device never enabled the server (nothing to measure).
    """
    from flexteleop.runtime.devices.udp import UdpEndpoint
    from flexteleop.runtime.safety import SafetyConfig
    from flexteleop.runtime.server import serve
    from flexteleop.scenarios import load_scenario

    sc = load_scenario(scenario)
    cfg = SafetyConfig(watchdog_s=0.5, overrun_streak=10**9)  # measure, do not stop
    with UdpEndpoint("127.0.0.1", 0) as ep:
        host, port = ep.address
        cmd = [sys.executable, "-m", "flexteleop.cli.main", "device", "sim", scenario,
               "--connect", f"{host}:{port}", "--duration-s", f"{duration_s:g}",
               "--rate-Hz", f"{rate_hz:g}"]
        dev = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        try:
            run = serve(sc, ep, duration_s=duration_s + 60.0, rate_hz=rate_hz, config=cfg,
                        until_disabled=True, handle_signals=False,
                        realtime_priority=realtime_priority)
            dev.wait(timeout=30)
        finally:
            if dev.poll() is None:
                dev.kill()
                dev.wait(timeout=10)
    log = run.log
    on = log["state_1"] == 1
    if on.sum() < 3:
        err = dev.stderr.read().decode(errors="replace") if dev.stderr else ""
        raise ParameterError("device", f"{label}: the device never enabled the server {err}")
    idx = np.nonzero(on)[0][1:]
    period, compute, late = log["period_s"][idx], log["compute_s"][idx], log["lateness_s"][idx]
    h = 1.0 / rate_hz
    m = run.summary["messages"]
    return RuntimeFigures(
        label, rate_hz, int(on.sum()), float(1.0 / np.mean(period)),
        float(np.percentile(period, 50)), float(np.percentile(period, 99)),
        float(np.max(period)), float(np.percentile(compute, 50)),
        float(np.percentile(compute, 99)), int(np.count_nonzero(late + compute > h)),
        int(m["received"]), int(sum(m["dropped"].values())),
        tuple(f["cause"] for f in run.summary["faults"]))


def _duration() -> float:
    raw = os.environ.get(ENV_DURATION, "2")
    try:
        d = float(raw)
    except ValueError:
        raise ParameterError(ENV_DURATION, f"not a number: {raw!r}") from None
    if not (d > 0 and math.isfinite(d)):
        raise ParameterError(ENV_DURATION, f"must be finite and > 0, got {raw!r}")
    return d


@register_suite("runtime", "the real-time server against `device sim` in another "
                           "process: rate, period jitter, compute time (a few s each)")
def suite(repeats: int) -> list[BenchRow]:
    """Rows: mean period, period p99, worst period, compute p99, per configuration."""
    d = _duration()
    raw = os.environ.get(ENV_RT_PRIORITY)
    prio = None
    if raw:
        try:
            prio = int(raw)
        except ValueError:
            raise ParameterError(ENV_RT_PRIORITY, f"not an integer: {raw!r}") from None
    rows: list[BenchRow] = []
    for label, scenario, rate in _CONFIGS:
        f = measure_runtime(label, scenario, rate, d, realtime_priority=prio)
        h = 1.0 / rate
        goal = label.startswith("ctr")
        tag = (f"{label} [{f.ticks} ticks, {f.achieved_rate_hz:.2f} Hz, "
               f"{f.deadline_misses} misses{', faults ' + ','.join(f.faults) if f.faults else ''}]")
        run = f"{f.ticks} ticks of one {d:g} s run"
        rows += [
            BenchRow("runtime", f"{tag}: mean period", 1.0 / f.achieved_rate_hz,
                     target_s=h * 1.0005 if goal else None, measured=f"mean of {run}"),
            BenchRow("runtime", f"{label}: period p99", f.period_p99_s,
                     target_s=h + 100e-6 if goal else None,
                     measured=f"99th percentile of {run}"),
            BenchRow("runtime", f"{label}: worst period", f.period_max_s,
                     target_s=2e-3 if goal else None, measured=f"worst of {run}"),
            BenchRow("runtime", f"{label}: compute p99", f.compute_p99_s,
                     measured=f"99th percentile of {run}"),
        ]
    return rows
