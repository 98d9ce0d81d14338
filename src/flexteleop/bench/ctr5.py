"""Benchmark of the ctr5 controller tick: warm solves + loaded Jacobian + IK.

The readings are recorded from a closed-loop run of the shipped ``ctr5`` scenario (the
step phase, 0.4 s at 1 kHz, noise-free), then replayed through a fresh
:class:`~flexteleop.ctr5.controllers.Ctr5PositionExchange`; each tick is timed with
``time.perf_counter_ns``. Target (issue 11): median <= 300 µs and p99 <= 600 µs.

Each default tick does two warm-started model solves (unloaded and loaded with −fs), the
loaded position Jacobian (``TubeLoopSolver.position_jacobian``: N + G + 4 = 9 passes of
the fig5 model on the 2x coarser sensitivity grid), the compiled IK step and, every
100th tick, the branch-aware check of the target (``_stable_target``: the free
solver's position compliance, a loaded solve at the measured joints and one at the
candidate, the Jacobi test; the tick's loaded Jacobian is reused when the check reaches
the same equilibrium). The suite prints the check ticks as a row of their own.

Three runs of ``flexteleop bench ctr5`` on the shared 2-core machine (load average
1.0-1.2, 2026-12-15; the code before this work, one run at load ~1.5-2.4, in brackets):
default tick median 114-118 µs [361], p99 237-285 µs [1856, preempted; 561-752 in
unpreempted runs before], max 699-749 µs (the check tick); the check tick alone
(every 100th, 6 per run) median 552-603 µs [1.7-2.1 ms]; Jacobian every 4th tick
80-84 µs [281], p99 235-257 µs; linear displacement 137-148 µs [389], p99 280-312 µs.
Parts: one warm solve 42-47 µs [115], position Jacobian 47-48 µs [121], Jacobian +
compliance 76-78 µs [181], Jacobi test 171-189 µs [342]. What changed: the tube-model
pass (the segment constants 1/ΣEI and EI/GJ hoisted out of the right-hand side: every
pass, hence every part, is faster), the loop solver's Newton matrix (its ω columns reset
from the force partials before each warm solve: fewer Newton passes in the unloaded
solve), the per-tick glue (eq. 19, DLS, projection, reading checks) in compiled calls,
and a cheaper check (position-only sensitivities, reuse of the tick's Jacobian and
FK(θ, 0), no allocations in the Jacobi test's station loop). Both targets are met with
margin by the median and p99; a check tick is at the 600 µs mark (552-603 µs median).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .registry import BenchRow, register_suite

__all__ = ["record_readings", "time_ticks"]

_SUITE = "ctr5"


class _Keep:
    def __init__(self) -> None:
        self.rows: list[tuple[Any, Any]] = []

    def record(self, k: int, t: float, master: Any, reading: Any, command: Any,
               plant: Any) -> None:
        self.rows.append((reading, master))


def record_readings(duration_s: float = 0.4) -> list[tuple[Any, Any]]:
    """(sensor reading, master reading) of each tick of the ctr5 scenario's step phase."""
    from ..runtime.clock import ClockStamped as _Stamped
    from ..runtime.clock import SimulatedClock
    from ..runtime.loop import run_loop
    from ..scenarios import load_scenario

    sc = load_scenario("ctr5", kind="ctr5")
    slave, sensor, master, ctrl = sc.build()
    keep = _Keep()
    clock = SimulatedClock(1.0 / ctrl.rate_hz)
    run_loop(master=_Stamped(master, clock), sensor=_Stamped(sensor, clock), plant=slave,
             controller=ctrl, clock=clock, n_ticks=int(duration_s * ctrl.rate_hz),
             recorder=keep)
    return keep.rows


def time_ticks(rows: list[tuple[Any, Any]], **controller_kw: Any) -> np.ndarray:
    """Per-tick wall time (s) of a fresh controller replaying ``rows`` (first tick excluded:
    it solves from rest)."""
    from ..ctr5.controllers import Ctr5PositionExchange
    from ..mechanics.tubes.torsional import TubeRobot

    ctrl = Ctr5PositionExchange(TubeRobot.from_toml("fig5"), **controller_kw)
    ctrl.reset(*rows[0])
    out = np.empty(len(rows))
    perf = time.perf_counter_ns
    for i, (r, m) in enumerate(rows):
        t0 = perf()
        ctrl.step(r, m)
        out[i] = (perf() - t0) * 1e-9
    return out[1:]


@register_suite(_SUITE, "the 5-DOF tube robot's controller tick on recorded readings: "
                        "median, 99th percentile, and where the time goes")
def suite(repeats: int) -> list[BenchRow]:
    """Median and p99 of the controller tick on recorded closed-loop readings."""
    rows = record_readings()
    rows_out: list[BenchRow] = []
    variants: tuple[tuple[str, dict[str, Any]], ...] = (
        ("default: exact displacement, Jacobian every tick", {}),
        ("exact displacement, Jacobian every 4th tick", {"jacobian_every": 4}),
        ("linear displacement C(-fs), one solve + Jacobian", {"linear_displacement": True}),
    )
    for label, kw in variants:
        runs = [time_ticks(rows, **kw) for _ in range(max(1, repeats // 25))]
        t = np.concatenate(runs)
        med, p99 = float(np.median(t)), float(np.percentile(t, 99))
        rows_out.append(BenchRow(_SUITE, f"ctr5 controller tick, {label} "
                                 f"(median; p99 {p99 * 1e6:.0f} us, max "
                                 f"{t.max() * 1e6:.0f} us, {t.size} ticks)",
                                 med, None, None, 300e-6,
                                 measured=f"median of {t.size} replayed ticks"))
        rows_out.append(BenchRow(_SUITE, f"ctr5 controller tick, {label} (p99)", p99, None,
                                 None, 600e-6,
                                 measured=f"99th percentile of {t.size} replayed ticks"))
        if not kw:
            # the target-check ticks (step k with (k - 1) % stability_every == 0; the
            # timed ticks start at step 2)
            every = 100
            chk = np.concatenate([r[every - 1::every] for r in runs])
            rows_out.append(BenchRow(_SUITE, f"ctr5 controller tick, {label}: the target-"
                                     f"check tick, every {every}th (median; max "
                                     f"{chk.max() * 1e6:.0f} us, {chk.size} ticks)",
                                     float(np.median(chk)), None, None, 600e-6,
                                     measured=f"median of {chk.size} check ticks"))
    rows_out.extend(_parts(rows, repeats))
    return rows_out


def _parts(rows: list[tuple[Any, Any]], repeats: int) -> list[BenchRow]:
    """Where a tick's time goes, at the recorded joints (no targets: the breakdown of the
    tick): one warm model solve, the position-only loaded Jacobian the default tick uses,
    the full Jacobian + compliance (``linear_displacement``), and the Jacobi stability
    test of the every-``stability_every``-th tick."""
    from ..mechanics.tubes.torsional import TubeRobot
    from .registry import time_call

    robot = TubeRobot.from_toml("fig5")
    loop = robot.solver()
    joints = [np.asarray(r.joints) for r, _ in rows]
    n = robot.n_tubes
    state = {"k": 0}

    def warm() -> None:
        state["k"] = (state["k"] + 1) % len(joints)
        th = joints[state["k"]]
        loop.solve(th[:n], robot.tube_translations(th[n:]), (0.01, 0.0, -0.02))

    warm()
    return [BenchRow(_SUITE, "ctr5 tick part: one warm model solve (recorded joints)",
                     time_call(warm, repeats)),
            BenchRow(_SUITE, "ctr5 tick part: loaded position Jacobian (3 x J, "
                     "TubeLoopSolver.position_jacobian)",
                     time_call(loop.position_jacobian, repeats)),
            BenchRow(_SUITE, "ctr5 tick part: loaded Jacobian + compliance (6 x J, 6 x 6, "
                     "TubeLoopSolver.sensitivity)",
                     time_call(loop.sensitivity, repeats)),
            BenchRow(_SUITE, "ctr5 tick part: Jacobi stability test (TubeLoopSolver.stability)",
                     time_call(loop.stability, max(1, repeats // 5)))]
