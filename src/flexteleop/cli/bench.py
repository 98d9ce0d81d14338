"""``flexteleop bench``: medians and ratios against reference solvers, same run."""

from __future__ import annotations

import click

from flexteleop.bench import bench_names, run_benchmarks
from flexteleop.cli._common import emit_json


def _us(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e6:10.1f}"


@click.command()
@click.option("--repeats", type=click.IntRange(min=1), default=50, show_default=True)
@click.option("--json", "as_json", is_flag=True, help="Print rows as JSON.")
@click.argument("suites", nargs=-1)
def bench(repeats: int, as_json: bool, suites: tuple[str, ...]) -> None:
    """Run benchmark SUITES (default: all). A benchmark, never a pass/fail test."""
    rows = run_benchmarks(list(suites) or None, repeats=repeats)
    if as_json:
        emit_json(
            [
                {
                    "suite": r.suite,
                    "name": r.name,
                    "median_s": r.median_s,
                    "reference": r.reference,
                    "reference_median_s": r.reference_median_s,
                    "speedup": r.speedup,
                    "target_s": r.target_s,
                    "meets_target": None if r.target_s is None else r.median_s <= r.target_s,
                }
                for r in rows
            ]
        )
        return
    click.echo(f"suites: {', '.join(list(suites) or bench_names())}; medians of {repeats} runs")
    click.echo(f"{'operation':44s} {'median µs':>10s} {'target µs':>10s} "
               f"{'ref µs':>10s} {'speedup':>8s}  reference")
    for r in rows:
        sp = "-" if r.speedup is None else f"{r.speedup:8.1f}x"
        click.echo(
            f"{r.suite + ': ' + r.name:44s} {_us(r.median_s)} {_us(r.target_s)} "
            f"{_us(r.reference_median_s)} {sp:>8s}  {r.reference or ''}"
        )
