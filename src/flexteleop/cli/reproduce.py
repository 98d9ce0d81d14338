"""``flexteleop reproduce``: run figure functions and write their files and a report.

Before any computing, the figure names, the seed and the ``--out`` folder are checked.
Each figure is committed as one group (flexteleop.files.FileSet): ``<name>.png``,
``<name>.csv``, ``<name>_<key>.csv`` and last its sidecar ``<name>.json`` (summary,
report section, provenance). ``summary.json`` and ``REPORT.md`` are then rebuilt from
every figure sidecar in the folder, so a partial run (``reproduce fig3``) into a folder
keeps the other figures' numbers and sections (docs/outputs.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from flexteleop._validation import MAX_SEED, check_seed
from flexteleop.cli._common import check_out, cli_provenance, emit_json, is_quiet, png_bytes
from flexteleop.figures import FigureConfig, FigureResult, figure_names, get_figure
from flexteleop.files import FileSet, csv_text, dumps_json
from flexteleop.scenarios._reader import recording_scenario_reads

_REPORT_HEADER = """# flexteleop: reproduction report

Paper: *Position-exchange teleoperation of flexible surgical robots* (its reading notes:
docs/reading-notes.md in the flexteleop repository). Each section sets the paper's
statements beside what was measured. Numbers come from `summary.json`; the data behind
each figure is in `<figure>.csv`, and `<figure>.json` records what produced it.

"""

#: Key of the provenance block in ``summary.json`` (never a figure name).
PROVENANCE_KEY = "provenance"


def _save_png(path: Path, fig: object) -> None:
    """Write a figure as PNG atomically (used by ``analyze --out``)."""
    from flexteleop.files import write_bytes_atomic

    write_bytes_atomic(path, png_bytes(fig))


def figure_files(out: Path, result: FigureResult, prov: dict[str, Any]) -> FileSet:
    """Stage ``<name>.png``, ``<name>.csv``, extra tables and the sidecar ``<name>.json``."""
    names = [f"{result.name}.png", f"{result.name}.csv",
             *(f"{result.name}_{key}.csv" for key in result.extra_tables), f"{result.name}.json"]
    prov = {**prov, "files": names}
    files = FileSet()
    files.add_bytes(out / names[0], png_bytes(result.figure, prov))
    files.add_text(out / names[1], csv_text(result.table))
    for key, table in result.extra_tables.items():
        files.add_text(out / f"{result.name}_{key}.csv", csv_text(table))
    files.add_text(out / names[-1], dumps_json({
        "figure": result.name, "summary": result.summary, "report": result.report.strip(),
        "provenance": prov}))
    return files


def write_figure(out: Path, result: FigureResult, prov: dict[str, Any] | None = None
                 ) -> list[Path]:
    """Write one figure's files as a group (sidecar last); return the paths written."""
    return figure_files(out, result, prov or cli_provenance()).commit()


def _read_sidecar(path: Path, name: str) -> dict[str, Any] | None:
    """A figure sidecar written by ``reproduce``, or None (absent, foreign or unreadable)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = (isinstance(doc, dict) and doc.get("figure") == name and "summary" in doc
          and isinstance(doc.get("report"), str) and isinstance(doc.get("provenance"), dict))
    return doc if ok else None


def _section_note(prov: dict[str, Any]) -> str:
    return (f"_Produced by flexteleop {prov.get('version')} (Python {prov.get('python')}) on "
            f"{prov.get('created_utc')}, seed {prov.get('seed')}._\n")


def rebuild_summary_and_report(out: Path, prov: dict[str, Any]) -> dict[str, Any]:
    """Rebuild ``summary.json`` and ``REPORT.md`` from every figure sidecar in ``out``."""
    summary: dict[str, Any] = {}
    sections: list[str] = []
    per_figure: dict[str, Any] = {}
    for name in figure_names():
        doc = _read_sidecar(out / f"{name}.json", name)
        if doc is None:
            continue
        summary[name] = doc["summary"]
        per_figure[name] = doc["provenance"]
        sections.append(doc["report"] + "\n\n" + _section_note(doc["provenance"]))
    summary[PROVENANCE_KEY] = {**prov, "files": ["summary.json", "REPORT.md"],
                               "figures": per_figure}
    files = FileSet()
    files.add_text(out / "REPORT.md", _REPORT_HEADER + "\n".join(sections))
    files.add_text(out / "summary.json", dumps_json(summary))
    files.commit()
    return summary


@click.command()
@click.option(
    "--out",
    "out",
    type=click.Path(path_type=Path),
    default=Path("results"),
    show_default=True,
    help="Folder for figures, data, summary.json and REPORT.md.",
)
@click.option("--seed", type=int, default=0, show_default=True,
              help=f"Seed for all randomness, 0..{MAX_SEED}.")
@click.option("--json", "as_json", is_flag=True,
              help="Print summary.json to stdout (with --list: the figures).")
@click.option("--list", "list_only", is_flag=True, help="List the figures and exit.")
@click.argument("figures", nargs=-1)
def reproduce(
    out: Path, seed: int, as_json: bool, list_only: bool, figures: tuple[str, ...]
) -> None:
    """Reproduce FIGURES (default: all) into OUT, with summary.json and REPORT.md.

    A partial run keeps the other figures already in OUT: summary.json and REPORT.md are
    rebuilt from every <figure>.json there.
    """
    from flexteleop.figures.registry import FIGURES

    if list_only:
        if as_json:  # same shape as `campaign --list --json`
            emit_json({"figures": [{"name": name, "description": FIGURES.description(name)}
                                   for name in figure_names()]})
            return
        for name in figure_names():
            click.echo(f"{name:16s} {FIGURES.description(name)}")
        return
    names = list(dict.fromkeys(figures)) or figure_names()
    fns = [(name, get_figure(name)) for name in names]  # unknown names fail before any work
    seed = check_seed("--seed", seed)
    check_out(out)
    config = FigureConfig(progress=not is_quiet(), seed=seed)
    prov = cli_provenance(seed=seed)
    done = 0
    try:
        for name, fn in fns:
            if not is_quiet():
                click.echo(f"[{name}] {FIGURES.description(name)}", err=True)
            with recording_scenario_reads() as reads:
                result = fn(config)
            scenario = None if not reads else reads[0] if len(reads) == 1 else {"files": reads}
            write_figure(out, result, {**prov, "scenario": scenario})
            done += 1
    except Exception:
        if done:  # the figures already written stay consistent with summary and report
            rebuild_summary_and_report(out, prov)
        raise
    summary = rebuild_summary_and_report(out, prov)
    if as_json:
        emit_json(summary)
    elif not is_quiet():
        click.echo(f"wrote {len(fns)} figure(s); summary.json and REPORT.md in {out} now cover "
                   f"{len(summary) - 1} figure(s)", err=True)
