"""``reproduce`` in worker processes: the same files as a serial run, figures that share
work kept together, progress with an estimate, and an interrupted run that rebuilds
summary.json and REPORT.md for the figures it finished (exit 130 / 143, one line)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

import flexteleop.figures.registry as reg
from flexteleop.cli.main import cli
from flexteleop.core.registry import Registry


# Module-level figure functions: picklable by reference, so they run in worker processes.
def _result(name: str, value: float, seed: int) -> reg.FigureResult:
    from matplotlib.figure import Figure

    fig = Figure()
    fig.add_subplot().plot([0, 1], [0, value])
    return reg.FigureResult(name=name, figure=fig, table={"x_m": value * np.ones(3)},
                            summary={"value_1": value + seed, "pid": os.getpid()},
                            report=f"## {name}\n\nvalue {value}.")


def fig_a(config):
    return _result("fa", 1.0, config.seed)


def fig_b(config):
    return _result("fb", 2.0, config.seed)


def fig_c(config):
    return _result("fc", 3.0, config.seed)


def fig_fails(config):
    from flexteleop.errors import SimulationDivergedError

    raise SimulationDivergedError("figure fc diverged", 1.0)


@pytest.fixture
def fake_table(monkeypatch):
    table: Registry = Registry("figure")
    for name, fn in (("fa", fig_a), ("fb", fig_b), ("fc", fig_c)):
        table.add(name, fn, f"fake {name}")
    monkeypatch.setattr(reg, "FIGURES", table)
    return table


def _invoke(*args):
    return CliRunner().invoke(cli, [*map(str, args)])


def _numbers(summary):
    return {k: v["value_1"] for k, v in summary.items() if k != "provenance"}


def test_workers_write_what_one_process_writes(tmp_path, fake_table):
    par, ser = tmp_path / "par", tmp_path / "ser"
    res = _invoke("reproduce", "--out", par, "--seed", "2", "--jobs", "2")
    assert res.exit_code == 0, res.output
    assert _invoke("-q", "reproduce", "--out", ser, "--seed", "2", "-j", "1").exit_code == 0
    sp = json.loads((par / "summary.json").read_text())
    ss = json.loads((ser / "summary.json").read_text())
    assert _numbers(sp) == _numbers(ss) == {"fa": 3.0, "fb": 4.0, "fc": 5.0}
    assert list(sp) == ["fa", "fb", "fc", "provenance"]  # report order, not finishing order
    assert {v["pid"] for k, v in sp.items() if k != "provenance"} != {os.getpid()}
    assert {v["pid"] for k, v in ss.items() if k != "provenance"} == {os.getpid()}
    assert (par / "REPORT.md").read_text().index("## fa") < (
        par / "REPORT.md").read_text().index("## fc")
    for name in ("fa", "fb", "fc"):
        assert (par / f"{name}.csv").read_text() == (ser / f"{name}.csv").read_text()
    # one progress line per figure, counted, with an estimate until the last
    lines = [ln for ln in res.stderr.splitlines() if ln.startswith("[")]
    assert [ln.split("]")[0] for ln in lines] == ["[1/3", "[2/3", "[3/3"]
    assert all("left)" in ln for ln in lines[:-1]) and lines[-1].endswith("done)")
    assert "in 2 processes" in res.stderr


def test_a_failing_figure_in_a_worker_is_one_error_line(tmp_path, fake_table):
    fake_table.remove("fc")
    fake_table.add("fc", fig_fails, "fails")
    lines = {}
    for jobs in ("2", "1"):
        out = tmp_path / jobs
        res = _invoke("-q", "reproduce", "--out", out, "-j", jobs)
        assert res.exit_code == 1, res.output
        lines[jobs] = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines[jobs]) == 1 and "Traceback" not in res.output, res.output
        summary = json.loads((out / "summary.json").read_text())
        assert "fc" not in summary and set(summary) <= {"fa", "fb", "provenance"}
    assert lines["2"] == lines["1"]  # the message a serial run gives
    assert lines["2"][0].startswith("error: figure fc diverged")


def test_work_groups_keep_shared_work_together_longest_first(monkeypatch):
    monkeypatch.setattr(reg, "SHARED_WORK", (("b", "a"), ("x", "y", "z")))
    monkeypatch.setattr(reg, "EXPECTED_S", {"a": 1.0, "b": 1.0, "c": 5.0, "y": 0.5, "z": 9.0})
    monkeypatch.setattr(reg, "DEFAULT_EXPECTED_S", 5.0)
    groups = reg.work_groups(["a", "b", "c", "z", "y", "q"])
    assert groups == [("y", "z"), ("c",), ("q",), ("b", "a")]  # 9.5, 5, 5 (default; a tie
    # keeps the order asked), 2 s
    assert sorted(n for g in groups for n in g) == ["a", "b", "c", "q", "y", "z"]


def test_the_shipped_figures_share_what_they_cache():
    groups = reg.work_groups(reg.figure_names())
    assert ("fig11", "fig12") in groups  # both read free_space_run's cached run
    assert sorted(n for g in groups for n in g) == sorted(reg.figure_names())
    assert set(reg.EXPECTED_S) == set(reg.figure_names())


# -- interrupted: a real process and a real signal ---------------------------------------

def _wait_for(path, proc, timeout_s=240.0):
    t_end = time.monotonic() + timeout_s
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < t_end, f"{path} not written in {timeout_s} s"
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "jobs", "status"), [
    (signal.SIGINT, "2", 130),   # Ctrl-C reaches every process of the terminal's group
    (signal.SIGTERM, "2", 143),  # SIGTERM reaches the main process only
    (signal.SIGTERM, "1", 143),
])
def test_interrupted_reproduce_rebuilds_summary_for_the_finished(tmp_path, sig, jobs, status):
    out = tmp_path / "r"
    # fig4 takes about a second; gain-tradeoff tens of seconds: it is the one cut short
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexteleop.cli.main", "-q", "reproduce", "--out", str(out),
         "-j", jobs, "fig4", "gain-tradeoff"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for(out / "fig4.json", proc)
        if sig == signal.SIGINT:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == status, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr and stdout == ""
    word = "interrupted" if sig == signal.SIGINT else "terminated"
    assert lines[0].startswith(f"error: {word}") and "fig4" in lines[0], lines[0]
    assert "summary.json and REPORT.md" in lines[0]
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["fig4", "provenance"]
    side = json.loads((out / "fig4.json").read_text())
    assert summary["fig4"] == side["summary"]
    report = (out / "REPORT.md").read_text()
    assert side["report"] in report and "gain-tradeoff" not in report
    assert not (out / "gain-tradeoff.json").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary left


def test_a_parallel_run_in_a_real_process_prints_nothing_else(tmp_path):
    # the workers' own stderr is the terminal's: nothing may reach it (no traceback from
    # a worker stopped while it exits)
    proc = subprocess.run(
        [sys.executable, "-m", "flexteleop.cli.main", "-q", "reproduce", "--out",
         str(tmp_path), "-j", "2", "fig4", "transparency"],
        capture_output=True, text=True, check=False, timeout=600)
    assert proc.returncode == 0 and proc.stderr == "" and proc.stdout == "", proc.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert list(summary) == ["fig4", "transparency", "provenance"]
