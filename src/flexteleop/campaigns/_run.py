"""Running one case: :func:`run_case` builds the scenario from plain data, runs it, and
returns its table row. Never raises for a bad case: the row says ``failed`` and why.

A case's scenario is parsed by :func:`flexteleop.scenarios.parse_scenario` (any
registered kind) and run with its ``run()``; the metrics read its result through
:class:`~flexteleop.campaigns._metrics.CampaignResult`, so a new system needs nothing
here. A campaign may also name its own runner, ``runner = "module:function"``, called
as ``function(case, data)`` and returning a mapping of metric name to value (a
:class:`~flexteleop.errors.SimulationDivergedError` it raises gives a ``diverged``
row).
"""

from __future__ import annotations

import importlib
import json
import os
import socket
import time
import traceback
from collections.abc import Sequence
from typing import Any

from flexteleop.campaigns._metrics import METRICS, RunOutcome
from flexteleop.campaigns._spec import CampaignScenario, Case
from flexteleop.errors import SimulationDivergedError

__all__ = ["STATUSES", "run_batch", "run_case", "run_scenario"]

#: Row statuses: a finished run, a run stopped by divergence (both "done"), a failure.
STATUSES = ("ok", "diverged", "failed")


def _version() -> str:
    import flexteleop

    return str(flexteleop.__version__)


def run_scenario(case: Case, data: dict[str, Any]) -> RunOutcome:
    """Parse the case's scenario (``flexteleop.scenarios.parse_scenario``, any registered
    kind) and run it; a divergence is an outcome, not an error."""
    from flexteleop.scenarios import parse_scenario

    scenario: CampaignScenario = parse_scenario(data, case.source, case.base_dir,
                                                kind=case.kind)
    try:
        return RunOutcome(case.kind, scenario, scenario.run())
    except SimulationDivergedError as exc:
        return RunOutcome(case.kind, scenario, None, str(exc))


def _cell(value: Any) -> Any:
    """A parameter value as a table cell: scalars as they are, lists/tables as JSON."""
    if isinstance(value, list | dict | tuple):
        return json.dumps(value, sort_keys=True)
    return value


def _custom(case: Case, data: dict[str, Any]) -> tuple[str, str, dict[str, Any]]:
    assert case.runner is not None
    mod, _, name = case.runner.partition(":")
    fn = getattr(importlib.import_module(mod), name)
    try:
        values = dict(fn(case, data))
    except SimulationDivergedError as exc:
        return "diverged", str(exc), {}
    return "ok", "", values


def run_case(case: Case) -> dict[str, Any]:
    """Build and run one case; return its row.

    Parameters
    ----------
    case : Case
        Plain data (see :class:`~flexteleop.campaigns.Case`).

    Returns
    -------
    dict
        ``case_id``, ``index``, one entry per axis (by its dotted key), ``seed``, one
        entry per metric (None where undefined), ``status`` (``ok``, ``diverged`` or
        ``failed``), ``error`` (the message; empty when ok), ``wall_time_s``,
        ``version`` (flexteleop's) and ``worker`` (``host:pid``).
    """
    t0 = time.perf_counter()
    row: dict[str, Any] = {"case_id": case.id, "index": case.index}
    row.update({k: _cell(v) for k, v in case.overrides})
    row["seed"] = case.seed
    metrics: dict[str, Any] = dict.fromkeys(case.metrics)
    status, error = "ok", ""
    try:
        data = case.scenario_data()
        if case.runner is not None:
            status, error, values = _custom(case, data)
            for name in case.metrics:
                metrics[name] = _plain_metric(values.get(name))
        else:
            outcome = run_scenario(case, data)
            if outcome.diverged is not None:
                status, error = "diverged", outcome.diverged
            for name in case.metrics:
                metrics[name] = METRICS[name](outcome)
    except Exception as exc:  # a failing case is a row, never an aborted campaign
        status = "failed"
        error = f"{type(exc).__name__}: {exc}".strip()
        if not str(exc):
            error += " at " + traceback.format_exc(limit=-1).strip().splitlines()[-2].strip()
        metrics = dict.fromkeys(case.metrics)
    row.update(metrics)
    row.update(status=status, error=error, wall_time_s=time.perf_counter() - t0,
               version=_version(), worker=f"{socket.gethostname()}:{os.getpid()}")
    return row


def _plain_metric(value: Any) -> Any:
    if value is None or isinstance(value, bool):
        return value
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def run_batch(cases: Sequence[Case]) -> list[dict[str, Any]]:
    """:func:`run_case` for each case (the unit of work sent to a Dask worker)."""
    return [run_case(c) for c in cases]


def warm_up(case: Case) -> float:
    """Run ``case`` once and discard its row (imports, numba kernels loaded); its
    wall time, s. Run on every worker before the timed first batch."""
    t0 = time.perf_counter()
    run_case(case)
    return time.perf_counter() - t0
