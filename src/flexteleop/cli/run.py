"""``flexteleop run``: run a TOML scenario of any kind and write its data, plot, summary.

The scenario's System (:func:`flexteleop.core.system.system_of`) simulates it and builds
the columns, summary and plot (:meth:`~flexteleop.core.system.System.run`); this command
only checks, names and writes the files.

The output folder is checked before the simulation starts. Everything is computed
(simulation, PNG bytes, summary) before the first file is written, and the four files
are committed as one group, the JSON last (flexteleop.files.FileSet), so a failure or a
signal leaves either all of them or none. The JSON and the NPZ carry the provenance
block (docs/outputs.md); the CSV and PNG are described by the JSON beside them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from flexteleop._validation import check_positive
from flexteleop.cli._callback_progress import callback_progress
from flexteleop.cli._common import check_out, cli_provenance, emit_json, is_quiet
from flexteleop.core.system import RunOutputs, system_of
from flexteleop.files import FileSet, csv_text, dumps_json, npz_bytes
from flexteleop.scenarios import load_scenario
from flexteleop.scenarios._reader import recording_scenario_reads


def _compute(sc: Any) -> RunOutputs:
    """Simulate through the scenario's System and build its outputs; writes nothing.

    A run whose health is not ``ok`` (divergence, limit cycle) raises
    :class:`~flexteleop.errors.SimulationDivergedError` naming the tick and time.
    """
    system = system_of(sc)
    with callback_progress(f"simulating {sc.name}") as cb:
        return system.run(sc, progress=cb)


@click.command()
@click.argument("scenario_file", metavar="FILE.toml|NAME")
@click.option("--out", "out", type=click.Path(path_type=Path),
              default=Path("results"), show_default=True,
              help="Folder for run_<file>.csv, .npz, .png and .json (<file>: the "
                   "scenario file's name without .toml, or the shipped NAME).")
@click.option("--duration-s", "duration_s", type=float, default=None,
              help="Override the scenario's duration_s, s (e.g. for a quick check).")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def run(scenario_file: str, out: Path, duration_s: float | None, as_json: bool) -> None:
    """Run a scenario FILE.toml, or a shipped one by NAME (fig3, fig4, palpation: 1-DOF;
    fig11, ctr_press: concentric tube robot; ctr5: the 5-DOF robot)."""
    check_out(out)
    with recording_scenario_reads() as reads:
        sc = load_scenario(scenario_file)
    if duration_s is not None:
        sc = sc.with_duration(check_positive("--duration-s", duration_s))
    outputs = _compute(sc)
    summary, msg = dict(outputs.summary), outputs.message
    # named after the command and the input file, not [scenario] name: no two commands
    # (`analyze palpation`) or files with the same name overwrite each other
    stem = out / f"run_{Path(scenario_file).name.removesuffix('.toml')}"
    paths = [stem.parent / f"{stem.name}{sfx}" for sfx in (".csv", ".npz", ".png", ".json")]
    prov = cli_provenance(seed=outputs.seed,
                          scenario=reads[0] if reads else None,
                          files=[p.name for p in paths])
    summary["provenance"] = prov
    files = FileSet()
    files.add_text(paths[0], csv_text(outputs.columns))
    files.add_bytes(paths[1], npz_bytes({**outputs.columns, **outputs.npz_extra}, prov))
    files.add_bytes(paths[2], outputs.png)
    files.add_text(paths[3], dumps_json(summary))
    files.commit()
    if as_json:
        emit_json(summary)
    elif not is_quiet():
        click.echo(f"{sc.name}: {msg}; wrote {stem}.csv/.npz/.png/.json", err=True)
