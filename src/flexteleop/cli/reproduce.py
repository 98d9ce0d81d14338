"""``flexteleop reproduce``: run figure functions and write their files and a report.

Before any computing, the figure names, the seed and the ``--out`` folder are checked.
Each figure is committed as one group (flexteleop.files.FileSet): ``<name>.png``,
``<name>.csv``, ``<name>_<key>.csv`` and last its sidecar ``<name>.json`` (summary,
report section, provenance). ``summary.json`` and ``REPORT.md`` are then rebuilt from
every figure sidecar in the folder, so a partial run (``reproduce fig3``) into a folder
keeps the other figures' numbers and sections (docs/outputs.md).

Figures run in worker processes, one per core (``--jobs``), the longest first; figures
that share a computation (``figures.registry.SHARED_WORK``) run in one process so that it
is done once. Each figure's files are written by the process that computed it. Ctrl-C
(SIGINT) or SIGTERM stops the workers, rebuilds ``summary.json`` and ``REPORT.md`` for
the figures finished and exits 130 / 143 with one line saying so.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import pickle
import queue
import signal
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from flexteleop._validation import MAX_SEED, check_seed
from flexteleop.cli._common import (
    check_out,
    cli_provenance,
    emit_json,
    is_quiet,
    png_bytes,
    signals_call,
)
from flexteleop.errors import FlexTeleopError
from flexteleop.figures import FigureConfig, FigureResult, figure_names, get_figure
from flexteleop.figures.registry import FigureFunction, expected_s, work_groups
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


def _run_figure(out: Path, name: str, fn: FigureFunction, config: FigureConfig,
                prov: dict[str, Any]) -> None:
    """Compute one figure and commit its files (recording the scenario files it read)."""
    with recording_scenario_reads() as reads:
        result = fn(config)
    scenario = None if not reads else reads[0] if len(reads) == 1 else {"files": reads}
    write_figure(out, result, {**prov, "scenario": scenario})


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling (to cross to the main process) with its message,
    else that message in a FlexTeleopError (for one) or a RuntimeError (for the rest)."""
    try:
        back = pickle.loads(pickle.dumps(exc))
        if isinstance(back, BaseException) and str(back) == str(exc):
            return back
    except Exception:
        pass
    if isinstance(exc, FlexTeleopError):
        return FlexTeleopError(str(exc))
    return RuntimeError(f"{type(exc).__name__}: {exc}")


def _worker(tasks: Any, events: Any, out: Path, config: FigureConfig,
            prov: dict[str, Any]) -> None:
    """Worker process: run groups of figures from ``tasks`` until ``None``; report each
    start, end and failure on ``events``.

    Ctrl-C at the terminal reaches every process of the group: the workers ignore SIGINT
    (from their start: :func:`_run_in_workers`) and the main process stops them with
    SIGTERM, which unwinds (temporary files removed; a commit in progress finishes)."""
    def stop(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)  # multiprocessing exits quietly on SystemExit

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, stop)
    try:
        _work(tasks, events, out, config, prov)
    finally:  # exiting now: a SIGTERM must not raise inside the atexit callbacks
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _work(tasks: Any, events: Any, out: Path, config: FigureConfig,
          prov: dict[str, Any]) -> None:
    parent = multiprocessing.parent_process()
    while True:
        try:
            group = tasks.get(timeout=1.0)
        except queue.Empty:
            if parent is not None and not parent.is_alive():
                return  # orphaned: nobody reads the results any more
            continue
        if group is None:
            return
        for name, fn in group:
            events.put(("start", name, None))
            t0 = time.perf_counter()
            try:
                _run_figure(out, name, fn, config, prov)
            except Exception as exc:
                events.put(("error", name, (_portable(exc), traceback.format_exc())))
                return
            events.put(("done", name, time.perf_counter() - t0))


class _Stopped(Exception):
    """SIGINT or SIGTERM reached the main process during the run."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def _signals_stop() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`_Stopped` for the duration (main thread only;
    elsewhere the dispositions are left as they are)."""
    def handler(signum: int, frame: object) -> None:
        raise _Stopped(signum)

    with signals_call(handler):
        yield


#: Thread pools of numpy's BLAS and of numba, one thread each in a worker process: the
#: workers already use every core, more threads would only take turns (set by the user,
#: these variables are left as they are).
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                     "NUMBA_NUM_THREADS")


@contextmanager
def _one_thread_each() -> Iterator[None]:
    """Environment of the worker processes started inside the block (see above)."""
    added = [v for v in _THREAD_VARIABLES if v not in os.environ]
    os.environ.update(dict.fromkeys(added, "1"))
    try:
        yield
    finally:
        for v in added:
            os.environ.pop(v, None)


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _picklable(fn: object) -> bool:
    try:
        pickle.dumps(fn)
    except Exception:
        return False
    return True


def _fmt_s(seconds: float) -> str:
    s = max(0, round(seconds))
    return f"{s // 60} min {s % 60:02d} s" if s >= 60 else f"{s} s"


class _Progress:
    """Per-figure progress lines with an estimate of the time left.

    The estimate scales :func:`~flexteleop.figures.registry.expected_s` of the figures
    not finished by how long the finished ones took against theirs, and spreads that
    over the workers (never less than the longest figure still to run).
    """

    def __init__(self, names: Sequence[str], workers: int, show: bool) -> None:
        self.total = len(names)
        self.left = {n: expected_s(n) for n in names}
        self.running: dict[str, float] = {}
        self.workers = workers
        self.show = show
        self.t0 = time.perf_counter()
        self.spent_s = 0.0
        self.expected_done_s = 0.0
        self.done: list[str] = []

    def start(self, name: str) -> None:
        self.running[name] = time.perf_counter()

    def finish(self, name: str, seconds: float) -> None:
        self.running.pop(name, None)
        self.done.append(name)
        self.spent_s += seconds
        self.expected_done_s += self.left.pop(name)
        if not self.show:
            return
        elapsed = time.perf_counter() - self.t0
        tail = "done"
        if self.left:
            speed = self.spent_s / self.expected_done_s if self.expected_done_s > 0 else 1.0
            now = time.perf_counter()
            rest = [max(speed * s - (now - self.running[n] if n in self.running else 0.0),
                        0.0) for n, s in self.left.items()]
            est = max(sum(rest) / self.workers, max(rest))
            tail = f"about {_fmt_s(est)} left"
        width = len(str(self.total))
        click.echo(f"[{len(self.done):{width}d}/{self.total}] {name:17s} {seconds:6.1f} s   "
                   f"(elapsed {_fmt_s(elapsed)}, {tail})", err=True)


def _run_here(out: Path, fns: list[tuple[str, FigureFunction]], config: FigureConfig,
              prov: dict[str, Any], progress: _Progress) -> None:
    for name, fn in fns:
        if progress.show:
            from flexteleop.figures.registry import FIGURES

            click.echo(f"[{name}] {FIGURES.description(name)}", err=True)
        progress.start(name)
        t0 = time.perf_counter()
        _run_figure(out, name, fn, config, prov)
        progress.finish(name, time.perf_counter() - t0)


def _run_in_workers(out: Path, fns: list[tuple[str, FigureFunction]], jobs: int,
                    config: FigureConfig, prov: dict[str, Any], progress: _Progress) -> None:
    """Run the figures in ``jobs`` worker processes (module docstring); return when all
    are written, raise the first failure, or :class:`_Stopped` on a signal. The workers
    are always gone when this returns."""
    by_name = dict(fns)
    groups = work_groups([n for n, _ in fns])
    # spawn: a clean interpreter per worker (fork would copy this process's threads and
    # locks); the numba kernels load from their on-disk cache there.
    ctx = multiprocessing.get_context("spawn")
    tasks = ctx.Queue()
    events = ctx.Queue()
    for g in groups:
        tasks.put([(n, by_name[n]) for n in g])
    workers = [ctx.Process(target=_worker, args=(tasks, events, out, config, prov),
                           daemon=True, name=f"flexteleop-reproduce-{i}")
               for i in range(min(jobs, len(groups)))]
    for _ in workers:
        tasks.put(None)
    pending = set(by_name)
    finished = False
    try:
        # Started with SIGINT ignored, which the new interpreters keep until _worker says
        # so: a Ctrl-C while they import would print their tracebacks.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if _main_thread() else None
        try:
            with _one_thread_each():
                for w in workers:
                    w.start()
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        while pending:
            try:
                event, name, data = events.get(timeout=0.5)
            except queue.Empty:
                if not any(w.is_alive() for w in workers) and events.empty():
                    codes = ", ".join(str(w.exitcode) for w in workers)
                    raise FlexTeleopError(
                        f"reproduce: the worker processes ended (exit codes {codes}) before "
                        f"figure(s) {', '.join(sorted(pending))} were written") from None
                continue
            if event == "start":
                progress.start(name)
            elif event == "done":
                pending.discard(name)
                progress.finish(name, data)
            else:
                exc, text = data
                if os.environ.get("FLEXTELEOP_TRACEBACK"):
                    click.echo(text, err=True, nl=False)
                raise exc
        finished = True
    finally:
        for w in workers:
            if finished:  # each has its end-of-work marker: let it exit by itself
                w.join(timeout=10.0)
            if w.is_alive():
                w.terminate()  # SIGTERM: a worker in the middle of a commit finishes it
        for w in workers:
            w.join(timeout=30.0)
            if w.is_alive():  # stuck in compiled code that never returns to Python
                w.kill()
                w.join()
        for q in (tasks, events):
            q.close()
            q.cancel_join_thread()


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
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
              help="Worker processes [default: one per core]; 1 runs every figure in this "
                   "process.")
@click.option("--json", "as_json", is_flag=True,
              help="Print summary.json to stdout (with --list: the figures).")
@click.option("--list", "list_only", is_flag=True, help="List the figures and exit.")
@click.argument("figures", nargs=-1)
def reproduce(
    out: Path, seed: int, jobs: int | None, as_json: bool, list_only: bool,
    figures: tuple[str, ...]
) -> None:
    """Reproduce FIGURES (default: all) into OUT, with summary.json and REPORT.md.

    A partial run keeps the other figures already in OUT: summary.json and REPORT.md are
    rebuilt from every <figure>.json there. Figures run in parallel, one worker process
    per core; Ctrl-C keeps the figures finished and rebuilds summary.json and REPORT.md
    for them (exit status 130, 143 after SIGTERM).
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
    prov = cli_provenance(seed=seed)
    quiet = is_quiet()
    jobs = min(jobs or _cores(), len(work_groups(names)))
    # A figure function that cannot be sent to a worker (a closure, a lambda) runs here.
    parallel = jobs > 1 and all(_picklable(fn) for _, fn in fns)
    workers = jobs if parallel else 1
    progress = _Progress(names, workers, show=not quiet)
    if parallel and not quiet:
        click.echo(f"reproducing {len(names)} figure(s) in {workers} processes", err=True)
    try:
        with _signals_stop():
            if parallel:  # workers draw no progress bars: they would interleave
                _run_in_workers(out, fns, workers, FigureConfig(progress=False, seed=seed),
                                prov, progress)
            else:
                _run_here(out, fns, FigureConfig(progress=not quiet, seed=seed), prov,
                          progress)
    except _Stopped as stop:
        summary = rebuild_summary_and_report(out, prov)
        what = ("interrupted" if stop.signum == signal.SIGINT else "terminated") + \
            f" ({stop})"
        # What this run wrote, read back from the sidecars: a worker may have committed a
        # figure whose "done" message had not arrived yet.
        per_figure = summary[PROVENANCE_KEY]["figures"]
        done = [n for n in names
                if per_figure.get(n, {}).get("created_utc") == prov.get("created_utc")]
        kept = ", ".join(done) or "none"
        click.echo(f"error: {what} after {len(done)} of {len(names)} figure(s) "
                   f"(finished: {kept}); summary.json and REPORT.md in {out} rebuilt for "
                   f"the {len(summary) - 1} figure(s) there", err=True)
        raise click.exceptions.Exit(128 + stop.signum) from None
    except Exception:
        # the figures already written stay consistent with the summary (a worker may have
        # written one whose "done" message had not arrived)
        if progress.done or any((out / f"{n}.json").exists() for n in names):
            rebuild_summary_and_report(out, prov)
        raise
    summary = rebuild_summary_and_report(out, prov)
    if as_json:
        emit_json(summary)
    elif not quiet:
        click.echo(f"wrote {len(fns)} figure(s) in {_fmt_s(time.perf_counter() - progress.t0)}; "
                   f"summary.json and REPORT.md in {out} now cover {len(summary) - 1} "
                   f"figure(s)", err=True)
