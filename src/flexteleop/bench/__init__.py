"""Benchmarks (not tests): medians and ratios against a reference measured in the same run."""

from flexteleop.bench.registry import (
    BENCHMARKS,
    BenchRow,
    MeasuredTime,
    bench_description,
    bench_names,
    run_benchmarks,
    time_call,
)

__all__ = ["BENCHMARKS", "BenchRow", "MeasuredTime", "bench_description", "bench_names",
           "run_benchmarks", "time_call"]
