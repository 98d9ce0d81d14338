"""The table of benchmark suites and a small timing helper.

A suite is a function ``suite(repeats) -> list[BenchRow]``. Each row times one
operation and, where there is one, a reference implementation of the same
computation (for example scipy ``solve_ivp``) measured in the same run, so that the
ratio is meaningful on whatever machine runs it. Each row says how its time was
measured (``measured``: "median of 50 calls", "99th percentile of 1998 ticks"), and its
``target_s`` is a goal to compare with, never a pass/fail test.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

from flexteleop.core.registry import Registry

__all__ = ["BENCHMARKS", "BenchRow", "MeasuredTime", "bench_names", "bench_description",
           "run_benchmarks", "time_call"]

_BENCH_MODULES: tuple[str, ...] = (
    "flexteleop.bench.onedof",
    "flexteleop.bench.rod_ctr",
    "flexteleop.bench.tubes",
    "flexteleop.bench.runtime",
    "flexteleop.bench.ctr5",
)


class MeasuredTime(float):
    """A time in s (a float) that remembers how it was measured (:func:`time_call`)."""

    measured: str

    def __new__(cls, seconds: float, measured: str) -> MeasuredTime:
        self = super().__new__(cls, seconds)
        self.measured = measured
        return self


def _measured(value: float | None) -> str:
    return value.measured if isinstance(value, MeasuredTime) else ""


@dataclass(frozen=True)
class BenchRow:
    """One benchmarked operation.

    Parameters
    ----------
    suite : str
        Suite name.
    name : str
        What was timed.
    median_s : float
        Median wall time of one call, s.
    reference : str or None
        What the reference implementation is.
    reference_median_s : float or None
        Median wall time of the reference, s.
    target_s : float or None
        The project's goal for ``median_s``, s, if it has one.
    measured : str
        How ``median_s`` was measured, in words ("median of 50 calls"); taken from a
        :class:`MeasuredTime` when not given.
    reference_measured : str
        The same for ``reference_median_s``.
    """

    suite: str
    name: str
    median_s: float
    reference: str | None = None
    reference_median_s: float | None = None
    target_s: float | None = None
    measured: str = ""
    reference_measured: str = ""

    def __post_init__(self) -> None:
        if not self.measured:
            object.__setattr__(self, "measured", _measured(self.median_s))
        if not self.reference_measured:
            object.__setattr__(self, "reference_measured", _measured(self.reference_median_s))
        for name in ("median_s", "reference_median_s", "target_s"):
            v = getattr(self, name)
            if isinstance(v, MeasuredTime):  # plain floats in the row (JSON, pickling)
                object.__setattr__(self, name, float(v))

    @property
    def meets_target(self) -> bool | None:
        """Whether ``median_s`` is within ``target_s`` (None without a target)."""
        return None if self.target_s is None else self.median_s <= self.target_s

    @property
    def speedup(self) -> float | None:
        """Reference time over our time (> 1 means faster than the reference)."""
        if self.reference_median_s is None:
            return None
        return self.reference_median_s / self.median_s


SuiteFunction = Callable[[int], list[BenchRow]]
#: suite name -> suite function; each bench module registers on import.
BENCHMARKS: Registry[SuiteFunction] = Registry("benchmark suite", _BENCH_MODULES)


def register_suite(name: str, description: str = ""
                   ) -> Callable[[SuiteFunction], SuiteFunction]:
    """Decorator adding a benchmark suite under ``name``, with a one-line description of
    what it times, for ``flexteleop bench --help`` and ``--list``."""
    return BENCHMARKS.decorator(name, description)


def bench_names() -> list[str]:
    """Registered suite names."""
    return BENCHMARKS.names()


def bench_description(name: str) -> str:
    """The one-line description of suite ``name``."""
    return BENCHMARKS.description(name)


def run_benchmarks(names: list[str] | None = None, repeats: int = 50) -> list[BenchRow]:
    """Run the named suites (all if ``None``) and return their rows."""
    # look every name up first: an unknown one fails before minutes of timing
    suites = [BENCHMARKS[name] for name in names or BENCHMARKS.names()]
    rows: list[BenchRow] = []
    for fn in suites:
        rows.extend(fn(repeats))
    return rows


def time_call(fn: Callable[[], object], repeats: int, warmup: int = 2) -> MeasuredTime:
    """Median wall time of ``fn()`` over ``repeats`` calls after ``warmup`` calls, s.

    For very fast calls, each sample loops enough times to last about 1 ms so that
    timer resolution does not dominate. The result says so (:attr:`MeasuredTime.measured`).
    """
    for _ in range(warmup):
        fn()
    t0 = time.perf_counter()
    fn()
    one = max(time.perf_counter() - t0, 1e-9)
    inner = max(1, int(1e-3 / one))
    samples = []
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        samples.append((time.perf_counter() - t0) / inner)
    n = max(1, repeats)
    if inner == 1:
        how = "one call" if n == 1 else f"median of {n} calls"
    else:  # each sample is the mean of `inner` calls
        how = f"mean of {inner} calls" if n == 1 else f"median of {n} means of {inner} calls"
    return MeasuredTime(statistics.median(samples), how)
