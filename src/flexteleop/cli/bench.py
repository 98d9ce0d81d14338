"""``flexteleop bench``: how fast the library runs here, beside a reference timed in the same run.

A benchmark, never a test: a missed target is flagged in the table (and ``meets_target``
in the JSON), and the exit status stays 0.
"""

from __future__ import annotations

from typing import Any

import click

from flexteleop.bench import BenchRow, bench_description, bench_names, run_benchmarks
from flexteleop.cli._common import emit_json

_MISSED = "MISSED"


def _us(x: float | None) -> str:
    return f"{'-':>10s}" if x is None else f"{x * 1e6:10.1f}"


def _verdict(r: BenchRow) -> str:
    return {None: "", True: "met", False: _MISSED}[r.meets_target]


class _BenchCommand(click.Command):
    """``bench --help`` lists the suites (from the registry, so it cannot drift)."""

    def format_help_text(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        super().format_help_text(ctx, formatter)
        with formatter.section("Suites"):
            formatter.write_dl([(n, bench_description(n)) for n in bench_names()])


def _row_json(r: BenchRow) -> dict[str, Any]:
    return {
        "suite": r.suite,
        "name": r.name,
        "median_s": r.median_s,
        "measured": r.measured,
        "reference": r.reference,
        "reference_median_s": r.reference_median_s,
        "reference_measured": r.reference_measured,
        "speedup": r.speedup,
        "target_s": r.target_s,
        "meets_target": r.meets_target,
    }


def _table(rows: list[BenchRow], suites: list[str], repeats: int) -> None:
    # numbers first, so they line up whatever the length of an operation's name
    click.echo(f"suites: {', '.join(suites)}. Each time is per call or per tick (lower is "
               f"better), measured as its row says (--repeats {repeats}: samples per timed "
               "call).")
    click.echo(f"{'time µs':>10s} {'target µs':>10s} {'':6s} {'ref µs':>10s} {'speedup':>8s}  "
               "operation (how measured); reference (how measured)")
    for r in rows:
        sp = "-" if r.speedup is None else f"{r.speedup:.1f}x"
        how = f" ({r.measured})" if r.measured else ""
        ref = "" if r.reference is None else (
            f"; {r.reference}" + (f" ({r.reference_measured})" if r.reference_measured else ""))
        click.echo(f"{_us(r.median_s)} {_us(r.target_s)} {_verdict(r):6s} "
                   f"{_us(r.reference_median_s)} {sp:>8s}  {r.suite}: {r.name}{how}{ref}")
    with_target = [r for r in rows if r.target_s is not None]
    missed = [r for r in with_target if not r.meets_target]
    if with_target:
        click.echo(f"targets: {len(with_target) - len(missed)} of {len(with_target)} met"
                   + (f"; {len(missed)} {_MISSED} (timings depend on the machine and its "
                      "load: compare with the reference beside it)" if missed else "."))


@click.command(cls=_BenchCommand)
@click.option("--repeats", type=click.IntRange(min=1), default=50, show_default=True,
              help="Timed samples per operation (slow references take fewer; each row "
                   "says how it was measured).")
@click.option("--list", "list_only", is_flag=True, help="List the suites and exit.")
@click.option("--json", "as_json", is_flag=True, help="Print rows (with --list: suites) as JSON.")
@click.argument("suites", nargs=-1)
def bench(repeats: int, list_only: bool, as_json: bool, suites: tuple[str, ...]) -> None:
    """Time SUITES (default: all; see below) beside a reference timed in the same run.

    Each row is one operation: its time per call, the project's target for it if it has
    one (a missed target is marked MISSED), and a reference implementation of the same
    computation with the speed-up over it. A benchmark, not a test: the exit status does
    not depend on the times.
    """
    if list_only:
        if as_json:
            emit_json({"suites": [{"name": n, "description": bench_description(n)}
                                  for n in bench_names()]})
        else:
            for n in bench_names():
                click.echo(f"{n:14s} {bench_description(n)}")
        return
    rows = run_benchmarks(list(suites) or None, repeats=repeats)
    if as_json:
        emit_json([_row_json(r) for r in rows])
        return
    _table(rows, list(suites) or bench_names(), repeats)
