"""``flexteleop campaign``: run a parameter campaign on Dask, list or plot campaigns.

``flexteleop campaign FILE_OR_NAME --out DIR`` runs (the ``run`` subcommand is implied),
``flexteleop campaign --list`` lists the shipped campaigns and
``flexteleop campaign plot DIR`` draws a results folder.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import click

from flexteleop.cli._common import (
    cli_parameters,
    cli_provenance,
    emit_json,
    is_quiet,
    signals_call,
)

#: Exit statuses after SIGINT and SIGTERM (128 + the signal, as ``flexteleop.cli.main``).
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM


class _CampaignGroup(click.Group):
    """A group whose default subcommand is ``run`` (``campaign FILE`` = ``campaign run
    FILE``), so that ``campaign plot DIR`` and ``campaign FILE --out DIR`` coexist."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if not args or args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


@click.group(cls=_CampaignGroup)
def campaign() -> None:
    """Parameter and robustness campaigns on dask.distributed.

    \b
    flexteleop campaign FILE_OR_NAME --out DIR [--scheduler tcp://host:8786]
    flexteleop campaign --list
    flexteleop campaign plot DIR [--metric M --x A --y B]
    """


@campaign.command("run")
@click.argument("file_or_name", required=False)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), help="Results folder.")
@click.option("--scheduler", default=None, help="Dask scheduler address (default: a "
              "LocalCluster of processes, one per core).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="LocalCluster workers (default: the machine's cores).")
@click.option("--max-cases", type=click.IntRange(min=1), default=None,
              help="Run only the first N cases (a quick look).")
@click.option("--retry-failed", is_flag=True, help="Rerun cases whose row says failed.")
@click.option("--list", "list_", is_flag=True, help="List the shipped campaigns.")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON summary.")
def run(file_or_name: str | None, out_dir: str | None, scheduler: str | None,
        workers: int | None, max_cases: int | None, retry_failed: bool, list_: bool,
        as_json: bool) -> None:
    """Run the campaign FILE_OR_NAME (a TOML file or a shipped name) into --out DIR.

    Rerunning into the same folder runs only the cases that have no row yet.
    """
    from flexteleop.campaigns import load_campaign, shipped_campaigns

    if list_:
        names = shipped_campaigns()
        if as_json:
            emit_json({"campaigns": [{"name": n, "cases": load_campaign(n).n_cases,
                                      "description": load_campaign(n).description}
                                     for n in names]})
            return
        for n in names:
            c = load_campaign(n)
            click.echo(f"{n:20s} {c.n_cases:6d} cases  {c.description}")
        return
    if file_or_name is None:
        raise click.UsageError("give a campaign file or name (or --list)")
    if out_dir is None:
        raise click.UsageError("--out DIR is required")
    if scheduler is not None and workers is not None:
        raise click.UsageError("--workers sizes the local cluster; with --scheduler the "
                               "cluster's workers are used")
    from flexteleop.campaigns import campaign_provenance
    from flexteleop.files import check_output_dir

    check_output_dir(out_dir)

    camp = load_campaign(file_or_name)
    n_total = camp.n_cases if max_cases is None else min(max_cases, camp.n_cases)
    prov = campaign_provenance(camp, command=click.get_current_context().command_path,
                               parameters=cli_parameters())
    summary = _run_reporting_signals(camp, out_dir, scheduler=scheduler, workers=workers,
                                     max_cases=max_cases, retry_failed=retry_failed,
                                     provenance=prov)
    if as_json:
        emit_json(summary.as_json())
    else:
        click.echo(f"{camp.name}: {n_total} cases, {summary.done} done, {summary.failed} "
                   f"failed, {summary.skipped} skipped (already in {out_dir})")
        if summary.n_tasks:
            click.echo(f"  {summary.n_tasks} tasks of up to {summary.batch_size} cases on "
                       f"{summary.workers} workers; compute {summary.compute_s:.3g} s, "
                       f"wall {summary.wall_s:.3g} s, scheduling overhead "
                       f"~{100 * summary.overhead_fraction:.2g} % of compute")
        click.echo(f"  table: {summary.table} (CSV: {summary.csv})")
    if summary.cases and summary.failed == summary.cases:
        raise click.ClickException(f"all {summary.cases} cases failed; the first: "
                                   f"{summary.first_error}")


@contextlib.contextmanager
def _signals_raise(received: list[int]) -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt (recording which arrived), so that the
    campaign unwinds, closes its cluster and says what it kept."""
    def handler(signum: int, frame: object) -> None:
        received.append(signum)
        raise KeyboardInterrupt

    with signals_call(handler):
        yield


def _run_reporting_signals(camp: Any, out_dir: str, **kwargs: Any) -> Any:
    """:func:`~flexteleop.campaigns.run_campaign` with a progress bar (unless
    ``--quiet``); a signal ends the command with one line saying what the folder keeps,
    and the status 130 (SIGINT) or 143 (SIGTERM)."""
    from flexteleop.campaigns import CampaignInterrupted, run_campaign

    received: list[int] = []
    try:
        with _signals_raise(received):
            if is_quiet():
                return run_campaign(camp, out_dir, **kwargs)
            with _bar(f"campaign {camp.name}") as report:
                return run_campaign(camp, out_dir, progress=report, **kwargs)
    except CampaignInterrupted as exc:
        term = bool(received) and received[0] == signal.SIGTERM
        what = "terminated (SIGTERM)" if term else "interrupted (SIGINT)"
        click.echo(f"error: {what}: {exc.kept} of {exc.total} cases kept in {exc.parts}; "
                   "rerun the same command to resume", err=True)
        raise click.exceptions.Exit(EXIT_SIGTERM if term else EXIT_SIGINT) from None


@contextlib.contextmanager
def _bar(description: str) -> Iterator[Any]:
    """A rich progress bar on stderr; yields ``report(done, total)`` (total 0: unknown).

    Drawn on a terminal only: into a file or a pipe it would leave a blank line."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    console = Console(stderr=True)
    if not console.is_terminal:
        yield lambda done, total: None
        return
    columns: Any = (*Progress.get_default_columns()[:1], BarColumn(), MofNCompleteColumn(),
                    TimeRemainingColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(description, total=None)

        def report(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total or None)

        yield report


@campaign.command("plot")
@click.argument("directory", type=click.Path(exists=True, file_okay=False))
@click.option("--metric", default=None, help="Metric column (default: [plot] metric, "
              "else stable_bool or the first metric).")
@click.option("--x", "x", default=None, help="Axis key on x (default: [plot] x or the "
              "first axis).")
@click.option("--y", "y", default=None, help="Axis key on y (default: [plot] y or the "
              "second axis).")
@click.option("--json", "as_json", is_flag=True, help="Print the PNG path as JSON.")
def plot(directory: str, metric: str | None, x: str | None, y: str | None,
         as_json: bool) -> None:
    """Heat map (grid) or scatter of a metric over two axes, stable region outlined.

    The folder is checked first (it must be writable: the PNG and the boundary cache go
    there); the analytic boundary, when the campaign asks for one, is computed once and
    kept in DIRECTORY/boundary-cache.json.
    """
    from flexteleop import __version__
    from flexteleop.campaigns import campaign_plot_data, read_results
    from flexteleop.files import check_output_dir, dumps_json
    from flexteleop.plotting.campaign import save_campaign_plot

    check_output_dir(directory, "DIRECTORY")
    if is_quiet():
        data = campaign_plot_data(Path(directory), metric=metric, x=x, y=y)
    else:
        with _bar("analytic boundary") as report:
            data = campaign_plot_data(Path(directory), metric=metric, x=x, y=y,
                                      progress=report)
    png = Path(directory) / f"{data.metric}__{_safe(data.x)}__{_safe(data.y)}.png"
    # The inputs: the campaign file (as the table's own provenance names it) and the table.
    meta, _ = read_results(Path(directory))
    made_by = meta.get("provenance") or {}
    prov = cli_provenance(files=[png.name], scenario=made_by.get("scenario"),
                          seed=made_by.get("seed"),
                          parameters={**cli_parameters(), "table": str(Path(directory) /
                                      "results.parquet"), "rows": data.n_rows})
    save_campaign_plot(data, png, {"Software": f"flexteleop {__version__}",
                                   "Description": dumps_json(prov)})
    if as_json:
        emit_json({"png": str(png), "metric": data.metric, "x": data.x, "y": data.y})
        return
    click.echo(f"wrote {png}")


def _safe(key: str) -> str:
    return key.replace(".", "-")
