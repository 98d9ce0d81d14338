"""``flexteleop reproduce``: run figure functions and write their files and a report."""

from __future__ import annotations

import datetime as _dt
import platform
from pathlib import Path

import click

from flexteleop import __version__
from flexteleop.cli._common import emit_json, is_quiet
from flexteleop.figures import FigureConfig, FigureResult, figure_names, get_figure
from flexteleop.files import write_bytes_atomic, write_csv, write_json, write_text_atomic

_REPORT_HEADER = """# flexteleop: reproduction report

Paper: *Position-exchange teleoperation of flexible surgical robots* (see
`shared/paper/`). Each section sets the paper's statements beside what this run
measured. Numbers come from `summary.json`; the data behind each figure is in
`<figure>.csv`.

"""


def _save_png(path: Path, fig: object) -> None:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)  # type: ignore[attr-defined]
    write_bytes_atomic(path, buf.getvalue())


def write_figure(out: Path, result: FigureResult) -> list[Path]:
    """Write ``<name>.png``, ``<name>.csv`` and extra tables; return the paths written."""
    written = [out / f"{result.name}.png", out / f"{result.name}.csv"]
    _save_png(written[0], result.figure)
    write_csv(written[1], result.table)
    for key, table in result.extra_tables.items():
        path = out / f"{result.name}_{key}.csv"
        write_csv(path, table)
        written.append(path)
    return written


@click.command()
@click.option(
    "--out",
    "out",
    type=click.Path(file_okay=False, path_type=Path),
    default=Path("results"),
    show_default=True,
    help="Folder for figures, data, summary.json and REPORT.md.",
)
@click.option("--seed", type=int, default=0, show_default=True, help="Seed for all randomness.")
@click.option("--json", "as_json", is_flag=True, help="Print summary.json to stdout.")
@click.option("--list", "list_only", is_flag=True, help="List the figure names and exit.")
@click.argument("figures", nargs=-1)
def reproduce(
    out: Path, seed: int, as_json: bool, list_only: bool, figures: tuple[str, ...]
) -> None:
    """Reproduce FIGURES (default: all) into OUT, with summary.json and REPORT.md."""
    from flexteleop.figures.registry import FIGURES

    names = list(figures) or figure_names()
    if list_only:
        for name in figure_names():
            click.echo(f"{name:16s} {FIGURES.description(name)}")
        return
    fns = [(name, get_figure(name)) for name in names]  # unknown names fail before any work
    config = FigureConfig(progress=not is_quiet(), seed=seed)
    summary: dict[str, object] = {}
    sections: list[str] = []
    for name, fn in fns:
        if not is_quiet():
            click.echo(f"[{name}] {FIGURES.description(name)}", err=True)
        result = fn(config)
        write_figure(out, result)
        summary[name] = result.summary
        sections.append(result.report.strip() + "\n")
    meta = (
        f"_flexteleop {__version__}, Python {platform.python_version()}, "
        f"{_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}, seed {seed}._\n\n"
    )
    write_json(out / "summary.json", summary)
    write_text_atomic(out / "REPORT.md", _REPORT_HEADER + meta + "\n".join(sections))
    if as_json:
        emit_json(summary)
    elif not is_quiet():
        click.echo(f"wrote {len(fns)} figure(s), summary.json and REPORT.md to {out}", err=True)
