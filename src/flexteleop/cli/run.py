"""``flexteleop run``: run a TOML scenario (1-DOF or CTR) and write its data, plot, summary.

The output folder is checked before the simulation starts. Everything is computed
(simulation, PNG bytes, summary) before the first file is written, and the four files
are committed as one group, the JSON last (flexteleop.files.FileSet), so a failure or a
signal leaves either all of them or none. The JSON and the NPZ carry the provenance
block (docs/outputs.md); the CSV and PNG are described by the JSON beside them.
"""

from __future__ import annotations

import io
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import click
import numpy as np

from flexteleop._validation import check_positive
from flexteleop.cli._callback_progress import callback_progress
from flexteleop.cli._common import check_out, cli_provenance, emit_json, is_quiet
from flexteleop.files import FileSet, csv_text, dumps_json, npz_bytes
from flexteleop.onedof.scenario import Scenario
from flexteleop.scenarios import load_scenario
from flexteleop.scenarios._reader import recording_scenario_reads


def _summary_1dof(sc: Scenario, res: Any) -> dict[str, Any]:
    law = sc.environment.contact_law()
    tissue = -res.fe_N
    return {
        "scenario": sc.name,
        "kind": "1dof",
        "description": sc.description,
        "source": sc.source,
        "controller": sc.controller,
        "rate_hz": sc.rate_hz,
        "delay_s": sc.delay_s,
        "derivative": sc.derivative,
        "environment": type(sc.environment).__name__,
        "operator": type(sc.operator).__name__,
        "duration_s": float(res.t_s[-1]),
        "n_samples": int(res.t_s.size),
        "n_steps": res.n_steps,
        "n_switch_intervals": res.n_switch_intervals,
        "n_events": res.n_events,
        "spectral_radius_1": res.spectral_radius,
        "message": res.message,
        "wall_time_s": res.wall_time_s,
        "final": {"p_m": res.p_m[-1], "q1_m": res.q1_m[-1], "q2_m": res.q2_m[-1],
                  "fh_N": res.fh_N[-1], "fe_N": res.fe_N[-1]},
        "max_tissue_force_N": float(np.max(tissue)),
        "max_penetration_m": float(np.max(res.q2_m - law.surface)),
        "params": sc.params.as_dict(),
    }


def _finite_or_none(x: float) -> float | None:
    """JSON has no inf: a settling time that never happened is ``null``."""
    return float(x) if math.isfinite(x) else None


def _summary_ctr(sc: Any, res: Any, wall_time_s: float) -> dict[str, Any]:
    from flexteleop.ctr.scenario import ctr_run_metrics

    m = ctr_run_metrics(res, sc.settling_fraction)
    return {
        "scenario": sc.name,
        "kind": "ctr",
        "description": sc.description,
        "source": sc.source,
        "controller": sc.controller,
        "rate_hz": sc.rate_hz,
        "environment": type(sc.environment).__name__,
        "master": sc.master.type,
        "duration_s": float(res.t_s[-1]),
        "n_ticks": int(res.t_s.size),
        "status": res.status,
        "message": res.message,
        "wall_time_s": wall_time_s,
        "step_m": m.step_m,
        "settling_fraction_1": sc.settling_fraction,
        "settling_band_m": m.settling_band_m,
        "settling_time_s": _finite_or_none(m.settling_time_s),
        "tip_settling_time_s": _finite_or_none(m.tip_settling_time_s),
        "final_tip_error_m": m.final_tip_error_m,
        "max_tip_error_m": m.max_tip_error_m,
        "final_tip_force_N": m.final_tip_force_N,
        "max_tip_force_N": m.max_tip_force_N,
        "final_master_force_N": m.final_master_force_N,
        "final": {"p_m": res.master_position_m[-1].tolist(), "q_m": res.tip_position_m[-1].tolist(),
                  "joints": res.joints_rad_m[-1].tolist(), "fs_N": res.master_force_N[-1].tolist(),
                  "fe_N": res.tip_force_N[-1].tolist()},
        "counters": dict(res.counters),
        "initial_joints": list(sc.joints),
        "gains": sc.gains.as_dict(),
    }


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    return buf.getvalue()


def _compute(sc: Any) -> tuple[Mapping[str, Any], dict[str, Any], bytes, str]:
    """Simulate and build (columns, summary, png bytes, one-line message); writes nothing.

    The columns go to the CSV and the NPZ; a CTR run's backbone snapshots
    (``snapshot_times_s``, ``snapshots_m``) only to the NPZ (see :func:`_npz_arrays`).
    A CTR run whose health is not ``ok`` (divergence, limit cycle) raises
    :class:`~flexteleop.errors.SimulationDivergedError` naming the tick and time.
    """
    title = f"{sc.name}: {sc.description}" if sc.description else sc.name
    if isinstance(sc, Scenario):
        from flexteleop.plotting.onedof_teleop import plot_run

        with callback_progress(f"simulating {sc.name}") as cb:
            res = sc.run(progress=cb)
        msg = f"{res.message}; {res.n_steps} steps in {res.wall_time_s:.3g} s"
        return res.to_columns(), _summary_1dof(sc, res), _png(plot_run(res, title=title)), msg
    if hasattr(sc, "compute_outputs"):  # kinds that build their own outputs (ctr5)
        out: tuple[Mapping[str, Any], dict[str, Any], bytes, str] = sc.compute_outputs()
        return out
    from flexteleop.ctr.scenario import ctr_result_columns
    from flexteleop.plotting.ctr_run import plot_ctr_run

    t0 = time.perf_counter()
    with callback_progress(f"simulating {sc.name}") as cb:
        res = sc.run(progress=cb)
    wall = time.perf_counter() - t0
    if res.status != "ok":
        from flexteleop.errors import SimulationDivergedError

        raise SimulationDivergedError(f"{sc.name}: {res.health.describe()}", res.health.time_s)
    summary = _summary_ctr(sc, res, wall)
    msg = f"{res.message}; {wall:.3g} s"
    cols = _CtrColumns(ctr_result_columns(res))
    cols.npz_extra = {"snapshot_times_s": res.snapshot_times_s, "snapshots_m": res.snapshots_m}
    return cols, summary, _png(plot_ctr_run(res, title=title)), msg


class _CtrColumns(dict[str, Any]):
    """CSV columns plus the arrays only the NPZ holds (backbone snapshots)."""

    npz_extra: dict[str, Any]


def _npz_arrays(columns: Mapping[str, Any]) -> dict[str, Any]:
    return {**columns, **getattr(columns, "npz_extra", {})}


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
    columns, summary, png, msg = _compute(sc)
    # named after the command and the input file, not [scenario] name: no two commands
    # (`analyze palpation`) or files with the same name overwrite each other
    stem = out / f"run_{Path(scenario_file).name.removesuffix('.toml')}"
    paths = [stem.parent / f"{stem.name}{sfx}" for sfx in (".csv", ".npz", ".png", ".json")]
    sensor = getattr(sc, "sensor", None)
    prov = cli_provenance(seed=getattr(sensor, "seed", None),
                          scenario=reads[0] if reads else None,
                          files=[p.name for p in paths])
    summary["provenance"] = prov
    files = FileSet()
    files.add_text(paths[0], csv_text(columns))
    files.add_bytes(paths[1], npz_bytes(_npz_arrays(columns), prov))
    files.add_bytes(paths[2], png)
    files.add_text(paths[3], dumps_json(summary))
    files.commit()
    if as_json:
        emit_json(summary)
    elif not is_quiet():
        click.echo(f"{sc.name}: {msg}; wrote {stem}.csv/.npz/.png/.json", err=True)
