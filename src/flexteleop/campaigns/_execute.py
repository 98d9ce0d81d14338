"""Running a campaign on ``dask.distributed``: :func:`run_campaign`.

* **Cluster.** A scheduler address (``tcp://host:8786``) or a ``distributed.Client``
  is used as given; otherwise a ``LocalCluster`` of worker *processes* is started, one
  per core (``threads_per_worker=1``; BLAS/OpenMP/numba threads set to 1 in the
  workers), and closed at the end.
* **Batching.** Cases are sent in batches (:func:`~flexteleop.campaigns.run_batch`).
  The first cases go one per task; from the mean compute time so far ``t_case`` and
  the measured round trip of an empty task ``t_task``, each later batch holds
  ``b = ceil(2 t_task / (0.1 t_case))`` cases, so scheduling costs at most 10 % of compute
  with a factor 2 to spare
  (capped so that every worker still gets work), with two batches per worker in flight.
  The estimate ``n_tasks t_task / compute`` is reported as ``overhead_fraction``.
* **Output.** Each finished batch is written at once as a part file (atomically); the
  results table is consolidated from the parts at the end (``_table``).
* **Resume.** A case whose id (content hash) already has a row in the folder is
  skipped: a rerun runs only the missing cases. Failed rows are kept unless
  ``retry_failed``.
* **Interrupts.** A KeyboardInterrupt (Ctrl-C; the CLI turns SIGTERM into one too)
  stops the loop, closes the LocalCluster cleanly and is re-raised as
  :class:`CampaignInterrupted`, which says how many cases the folder keeps (their part
  files; a rerun resumes from them). The LocalCluster's worker processes ignore SIGINT
  (:func:`dask_setup`), so a Ctrl-C at the terminal, which reaches the whole process
  group, stops the campaign and not its workers mid-task.
* **Worker faults.** A worker that dies takes its running batch with it; the scheduler
  resubmits that batch to another worker (up to ``distributed.scheduler.allowed-failures``
  times). If a batch still cannot finish (``KilledWorker``), its cases are resubmitted
  one by one; a single case that still fails is retried at the end alone (a bystander
  of a dying worker is blamed too), and if it then kills its worker again it becomes a
  failed row. A batch's rows are written once, when its result arrives, so none is lost
  or doubled.
"""

from __future__ import annotations

import dataclasses
import math
import os
import statistics
import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from flexteleop.campaigns._metrics import METRICS
from flexteleop.campaigns._run import _cell, _version, run_batch, warm_up
from flexteleop.campaigns._spec import Campaign, Case
from flexteleop.campaigns._table import (
    PARQUET_PROVENANCE_KEY,
    RESULTS_CSV,
    RESULTS_PARQUET,
    consolidate,
    next_sequence,
    read_parts,
    schema_for,
    write_part,
)
from flexteleop.errors import ParameterError
from flexteleop.files import check_output_dir, dumps_json, provenance, write_json

__all__ = ["CampaignInterrupted", "CampaignSummary", "campaign_provenance", "dask_setup",
           "run_campaign", "write_campaign_json"]

#: Largest share of compute time that scheduling may take.
OVERHEAD_TARGET = 0.1
#: Batches are sized for OVERHEAD_TARGET / _SIZING_MARGIN.
_SIZING_MARGIN = 2.0
#: Batches kept in flight per worker once the batch size is known.
WINDOW_PER_WORKER = 2
#: Assumed round trip of a task when it cannot be measured, s.
_DEFAULT_TASK_OVERHEAD_S = 0.01
#: Environment of LocalCluster worker processes.
WORKER_ENV = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1,
              "NUMBA_NUM_THREADS": 1, "MALLOC_TRIM_THRESHOLD_": 65536}


@dataclasses.dataclass(frozen=True)
class CampaignSummary:
    """Counters of one :func:`run_campaign` call.

    Attributes
    ----------
    cases : int
        Cases selected (all, or the first ``max_cases``).
    done : int
        Selected cases with a finished row (``ok`` or ``diverged``) after this run.
    failed : int
        Selected cases with a ``failed`` row.
    skipped : int
        Cases not run because the folder already held their row.
    table, csv : Path
        The results table (Parquet) and its CSV.
    batch_size : int
        Largest number of cases per task (0: nothing ran).
    n_tasks : int
        Tasks submitted.
    compute_s : float
        Sum of the cases' wall times, s.
    task_overhead_s : float
        Measured round trip of an empty task, s.
    overhead_fraction : float
        ``n_tasks × task_overhead_s / compute_s`` (0 when nothing ran).
    wall_s : float
        Elapsed time of the call, s.
    workers : int
        Workers at the start.
    first_error : str
        The message of the first selected case with a ``failed`` row (empty if none).
    """

    cases: int
    done: int
    failed: int
    skipped: int
    table: Path
    csv: Path
    batch_size: int = 0
    n_tasks: int = 0
    compute_s: float = 0.0
    task_overhead_s: float = 0.0
    overhead_fraction: float = 0.0
    wall_s: float = 0.0
    workers: int = 0
    first_error: str = ""

    def as_json(self) -> dict[str, Any]:
        """``{"cases", "done", "failed", "skipped", "table"}`` (the CLI's ``--json``)."""
        return {"cases": self.cases, "done": self.done, "failed": self.failed,
                "skipped": self.skipped, "table": str(self.table)}


class CampaignInterrupted(KeyboardInterrupt):
    """:func:`run_campaign` was interrupted; what the results folder keeps.

    A KeyboardInterrupt still, so that code which stops on Ctrl-C stops here too.

    Attributes
    ----------
    kept : int
        Selected cases whose row is in the folder's part files (this run's and earlier).
    total : int
        Cases selected.
    parts : Path
        The part files' folder (``DIR/parts``).
    """

    def __init__(self, kept: int, total: int, parts: Path) -> None:
        super().__init__(f"{kept} of {total} cases kept in {parts}")
        self.kept, self.total, self.parts = kept, total, parts


def dask_setup(worker: Any) -> None:
    """Worker preload of the campaign's LocalCluster: ignore SIGINT.

    A Ctrl-C at the terminal goes to the whole process group; the campaign process
    stops its workers itself (cleanly, by closing the cluster), so a worker must not
    die of it mid-task with a traceback.
    """
    import signal
    import threading

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _schema(campaign: Campaign) -> Any:
    metric_types = [(m, METRICS[m].dtype if m in METRICS and campaign.runner is None
                     else float) for m in campaign.metrics]
    return schema_for([(a.key, a.values) for a in campaign.axes], metric_types)


def campaign_provenance(campaign: Campaign, *, command: str | None = None,
                        parameters: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The provenance block (:func:`flexteleop.files.provenance`) of a campaign's outputs.

    ``scenario`` holds the campaign file (``source``, ``toml``: its text) and the base
    scenario's name; ``seed`` is the campaign's seed when it has one, else None (its
    seeds are in ``campaign.json``).
    """
    return provenance(
        command=command or "flexteleop.campaigns.run_campaign",
        parameters=parameters, seed=campaign.seeds[0] if len(campaign.seeds) == 1 else None,
        scenario={"source": campaign.source, "toml": campaign.text,
                  "base_scenario": campaign.scenario_source},
        files=[RESULTS_PARQUET, RESULTS_CSV, "campaign.json", "summary.json", "parts/"])


def _with_provenance(schema: Any, prov: Mapping[str, Any]) -> Any:
    """``schema`` with the provenance block as JSON in its metadata (key ``provenance``)."""
    return schema.with_metadata({**(schema.metadata or {}),
                                 PARQUET_PROVENANCE_KEY: dumps_json(prov).encode("utf-8")})


def write_campaign_json(campaign: Campaign, out_dir: Path,
                        prov: Mapping[str, Any] | None = None) -> Path:
    """``DIR/campaign.json``: what ``campaign plot`` needs (axes, metrics, base scenario),
    and the provenance block."""
    doc = {
        "name": campaign.name, "description": campaign.description, "kind": campaign.kind,
        "source": campaign.source, "scenario_source": campaign.scenario_source,
        "base_dir": campaign.base_dir, "base": campaign.base,
        "axes": [{"key": a.key, "values": list(a.values), "log": a.log,
                  "sampled": a in campaign.sample_axes} for a in campaign.axes],
        "metrics": list(campaign.metrics), "seeds": list(campaign.seeds),
        "plot": dataclasses.asdict(campaign.plot),
        "provenance": dict(prov) if prov is not None else campaign_provenance(campaign),
    }
    return write_json(out_dir / "campaign.json", doc)


def _failed_row(case: Case, message: str) -> dict[str, Any]:
    """The row of a case whose task could not finish (its worker kept dying)."""
    return {"case_id": case.id, "index": case.index,
            **{k: _cell(v) for k, v in case.overrides}, "seed": case.seed,
            **dict.fromkeys(case.metrics), "status": "failed", "error": message,
            "wall_time_s": 0.0, "version": _version(), "worker": ""}


def _cpu_count() -> int:
    """Cores this process may use (affinity-aware where the OS tells)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS, Windows
        return max(1, os.cpu_count() or 1)


def _noop(x: int) -> int:
    return x


class _Client:
    """The client and, when we started it, the LocalCluster (closed on exit)."""

    def __init__(self, scheduler: Any, workers: int | None, quiet_logs: bool = True) -> None:
        import logging

        import dask
        from distributed import Client, LocalCluster

        self.cluster = None
        self.own = False
        if scheduler is not None and not isinstance(scheduler, str):
            self.client = scheduler  # a distributed.Client
            return
        if isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout="30s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError("scheduler", f"cannot connect to {scheduler!r}: "
                                     f"{exc}") from None
            self.own = True
            return
        n = _cpu_count() if workers is None else workers
        if n < 1:
            raise ParameterError("workers", f"must be >= 1, got {n}")
        env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
        env.update(WORKER_ENV)
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            # No dashboard; the scheduler's HTTP server (it starts one anyway) on a free
            # port, not its fixed default 8787, so two campaigns can run at once.
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None, preload=[__name__],
                                        scheduler_kwargs={"dashboard_address": ":0"},
                                        silence_logs=logging.ERROR if quiet_logs else
                                        logging.WARNING)
        self.client = Client(self.cluster)
        self.own = True

    def n_workers(self) -> int:
        return max(1, len(self.client.scheduler_info(n_workers=-1)["workers"]))

    def close(self) -> None:
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


def _task_overhead(client: Any, n: int = 5) -> float:
    """Median round trip (submit → result) of an empty task, s."""
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        try:
            client.submit(_noop, i, pure=False).result()
        except Exception:  # a worker died under it (restarting workers): measure again
            continue
        times.append(time.perf_counter() - t0)
    return float(statistics.median(times)) if times else _DEFAULT_TASK_OVERHEAD_S


def _batch_size(t_case: float, t_task: float, remaining: int, n_workers: int) -> int:
    """Cases per task so that ``t_task <= OVERHEAD_TARGET × b × t_case`` (module doc)."""
    # sized for half the target: the mean case time drifts, and the first one-case
    # tasks and the last partial batch add tasks
    b = max(1, math.ceil(_SIZING_MARGIN * t_task / (OVERHEAD_TARGET * max(t_case, 1e-9))))
    # every worker should get work; the overhead of a tiny campaign does not matter
    return max(1, min(b, math.ceil(remaining / n_workers)))


def run_campaign(
    campaign: Campaign,
    out_dir: str | os.PathLike[str],
    *,
    scheduler: Any = None,
    workers: int | None = None,
    max_cases: int | None = None,
    retry_failed: bool = False,
    progress: Callable[[int, int], object] | None = None,
    provenance: Mapping[str, Any] | None = None,
) -> CampaignSummary:
    """Run the cases of ``campaign`` that ``out_dir`` has no row for, on Dask.

    Parameters
    ----------
    campaign : Campaign
    out_dir : path
        Results folder (created); see :mod:`flexteleop.campaigns._table` for its files.
    scheduler : str, distributed.Client or None
        Scheduler address, or a connected client; None starts a LocalCluster.
    workers : int, optional
        LocalCluster workers (default: the machine's cores).
    max_cases : int, optional
        Only the first ``max_cases`` cases (a quick look; a later full run adds the rest).
    retry_failed : bool
        Rerun cases whose row says ``failed``.
    progress : callable(done, total), optional
        Called as batches finish (``done`` counts finished rows of this run).
    provenance : mapping, optional
        The provenance block of the outputs (default :func:`campaign_provenance`): in
        ``campaign.json`` and ``summary.json`` (the CSV's sidecars) and in the schema
        metadata of every Parquet file (key ``provenance``, JSON).

    Raises
    ------
    CampaignInterrupted
        On KeyboardInterrupt (the rows finished so far are kept).

    Returns
    -------
    CampaignSummary
    """
    t_start = time.perf_counter()
    out = check_output_dir(out_dir, "out_dir")
    out.mkdir(parents=True, exist_ok=True)
    if max_cases is not None and max_cases < 1:
        raise ParameterError("max_cases", f"must be >= 1, got {max_cases}")
    cases = campaign.cases(max_cases)
    prov = dict(provenance) if provenance is not None else campaign_provenance(campaign)
    schema = _with_provenance(_schema(campaign), prov)
    write_campaign_json(campaign, out, prov)
    existing, _ = read_parts(out)
    todo = [c for c in cases if c.id not in existing or (
        retry_failed and existing[c.id]["status"] == "failed")]
    skipped = len(cases) - len(todo)
    stats: dict[str, Any] = {"batch_size": 0, "n_tasks": 0, "compute_s": 0.0,
                             "task_overhead_s": 0.0, "workers": 0}
    if todo:
        try:
            _execute(todo, out, schema, scheduler, workers, progress, stats)
        except KeyboardInterrupt as exc:  # the cluster is closed by now (_execute)
            rows, _ = read_parts(out)
            kept = sum(1 for c in cases if c.id in rows)
            raise CampaignInterrupted(kept, len(cases), out / "parts") from exc
    all_ids = [c.id for c in campaign.cases()]
    pq_path, csv_path, _ = consolidate(out, all_ids, schema)
    rows, _ = read_parts(out)
    selected = [rows.get(c.id) for c in cases]
    failed = sum(1 for r in selected if r is not None and r["status"] == "failed")
    done = sum(1 for r in selected if r is not None and r["status"] != "failed")
    first_error = next((str(r["error"]) for r in selected
                        if r is not None and r["status"] == "failed"), "")
    frac = (stats["n_tasks"] * stats["task_overhead_s"] / stats["compute_s"]
            if stats["compute_s"] > 0 else 0.0)
    summary = CampaignSummary(len(cases), done, failed, skipped, pq_path, csv_path,
                              stats["batch_size"], stats["n_tasks"], stats["compute_s"],
                              stats["task_overhead_s"], frac, time.perf_counter() - t_start,
                              stats["workers"], first_error)
    doc = dataclasses.asdict(summary)
    doc.update(table=str(pq_path), csv=str(csv_path), provenance=prov)
    write_json(out / "summary.json", doc)
    return summary


def _execute(todo: Sequence[Case], out: Path, schema: Any, scheduler: Any,
             workers: int | None, progress: Callable[[int, int], object] | None,
             stats: dict[str, Any]) -> None:
    from distributed import as_completed

    total = len(todo)
    conn = _Client(scheduler, workers)
    try:
        client = conn.client
        nw = conn.n_workers()
        stats["workers"] = nw
        try:  # load modules and numba kernels everywhere, so that timings are warm
            client.run(warm_up, todo[0])
        except Exception:
            pass
        t_task = _task_overhead(client)
        stats["task_overhead_s"] = t_task
        seq = next_sequence(out)
        tag = f"{os.getpid():x}"  # two clients writing one folder never share a name
        finished = 0
        batches: dict[Any, list[Case]] = {}

        def submit(batch: list[Case]) -> Any:
            fut = client.submit(run_batch, batch, pure=False)
            batches[fut] = batch
            stats["n_tasks"] += 1
            return fut

        # The first cases go one per task (the timing probe); after that, batches are
        # sized from the mean compute time so far and kept WINDOW_PER_WORKER per worker
        # in flight, so later batches follow what the cases really cost.
        queue = deque(todo[nw:])
        n_rest = len(queue)  # the cap "every worker gets work" is taken once, not per batch
        n_first = min(nw, len(todo))
        pending = as_completed([submit([c]) for c in todo[:nw]])
        window = WINDOW_PER_WORKER * nw
        timed = 0
        suspects: list[Case] = []

        def top_up() -> None:
            t_case = stats["compute_s"] / max(timed, 1)
            while queue and len(batches) < window:
                size = _batch_size(t_case, t_task, n_rest, nw)
                stats["batch_size"] = max(stats["batch_size"], size)
                pending.add(submit([queue.popleft() for _ in range(min(size, len(queue)))]))

        for fut in pending:
            batch = batches.pop(fut)
            try:
                rows = fut.result()
            except Exception:  # KilledWorker: its worker(s) died while running it
                rows = []
                if len(batch) > 1:
                    for c in batch:
                        pending.add(submit([c]))
                else:  # maybe only a bystander of a dying worker: retry alone, later
                    suspects.append(batch[0])
            fut.release()
            if rows:
                write_part(out, seq, rows, schema, tag=tag)
                seq += 1
                finished += len(rows)
                timed += len(rows)
                stats["compute_s"] += sum(float(r.get("wall_time_s") or 0.0) for r in rows)
                if progress is not None:
                    progress(finished, total)
            if timed >= n_first or not batches:
                top_up()
        # One at a time, with nothing else running: a case that still kills its worker
        # is the culprit, and becomes a failed row.
        for case in suspects:
            fut = submit([case])
            try:
                rows = fut.result()
            except Exception as exc:
                rows = [_failed_row(case, f"{type(exc).__name__}: {exc}")]
            fut.release()
            write_part(out, seq, rows, schema, tag=tag)
            seq += 1
            finished += len(rows)
            if progress is not None:
                progress(finished, total)
    finally:
        conn.close()
