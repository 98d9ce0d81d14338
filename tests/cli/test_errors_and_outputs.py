"""CLI: one `error:` line and status 1 for every error; outputs that record what produced
them, get the umask, survive SIGTERM and partial reproduces (docs/outputs.md)."""

import importlib
import importlib.resources
import json
import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli

DATA = Path(__file__).resolve().parents[1] / "data"


def invoke(*args):
    return CliRunner().invoke(cli, ["-q", *map(str, args)])


def assert_one_error_line(res, *needles):
    assert res.exit_code == 1, res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    for n in needles:
        assert n in lines[0], lines[0]


# -- usage errors: same form and status as every other error ------------------------------

@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["stiffness", "--bogus"], ["--bogus", "flexteleop stiffness --help"]),
        (["stiffness", "--rate-hz", "abc"], ["--rate-hz", "float"]),
        (["rod", "--stiffness", "1,1,1", "--tip-force", "0,0,0"], ["--length"]),
        (["no-such-command"], ["no-such-command"]),
        (["analyze", "passivity", "--derivative", "wrong"], ["--derivative", "exact"]),
        (["bench", "--repeats", "0"], ["--repeats", "1"]),
    ],
)
def test_usage_errors_are_one_error_line_with_status_1(args, needles):
    assert_one_error_line(invoke(*args), *needles)


@pytest.mark.parametrize("args", [[], ["analyze"], ["ctr"]])
def test_a_bare_group_prints_its_help(args):
    res = CliRunner().invoke(cli, args)
    assert res.exit_code == 0 and "Usage:" in res.stdout and res.stderr == ""


def test_usage_error_in_a_real_process():
    proc = subprocess.run([sys.executable, "-m", "flexteleop.cli.main", "stiffness", "--bogus"],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 1
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1
    assert "Usage:" not in proc.stderr and "Error:" not in proc.stderr


# -- checks before any computing ---------------------------------------------------------

def _bad_out(tmp_path, kind):
    f = tmp_path / "file"
    f.write_text("x")
    return {"file": f, "under-file": f / "sub", "proc": Path("/proc/flexteleop-out")}[kind]


@pytest.mark.parametrize("kind", ["file", "under-file", "proc"])
def test_run_checks_out_before_simulating(tmp_path, kind, monkeypatch):
    import flexteleop.cli.run as run_mod

    def never(*a, **k):
        # (no "--out" in this message: the CLI turns it into an error line too)
        raise AssertionError("simulated too early")

    monkeypatch.setattr(run_mod, "_compute", never)
    res = invoke("run", "fig3", "--out", _bad_out(tmp_path, kind))
    assert_one_error_line(res, "--out")
    assert "too early" not in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize("kind", ["file", "under-file", "proc"])
def test_reproduce_checks_out_before_computing(tmp_path, kind, fake_figures):
    res = invoke("reproduce", "--out", _bad_out(tmp_path, kind), "fa")
    assert_one_error_line(res, "--out")
    assert fake_figures["calls"] == []


@pytest.mark.parametrize("kind", ["file", "under-file", "proc"])
def test_analyze_checks_out_before_computing(tmp_path, kind, monkeypatch):
    # the module (the package re-exports a function of the same name)
    tr_mod = importlib.import_module("flexteleop.onedof.analysis.transparency")

    def never(*a, **k):
        raise AssertionError("computed too early")

    monkeypatch.setattr(tr_mod, "transparency", never)
    res = invoke("analyze", "transparency", "--out", _bad_out(tmp_path, kind))
    assert_one_error_line(res, "--out")
    assert "too early" not in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["reproduce", "--seed", "-1", "fa"], ["--seed", "[0, 4294967295]"]),
        (["reproduce", "--seed", str(2**32), "fa"], ["--seed", "[0, 4294967295]"]),
        (["stiffness", "--param", "kl=1e-300"], ["kl", "between 1e-09 and 1e+09"]),
        (["run", "fig3", "--duration-s", "1e9"], ["duration_s", "limit of 4 GiB"]),
        (["run", "fig11", "--duration-s", "1e9"], ["duration", "limit of 4 GiB"]),
        (["stiffness", "--rate-hz", "1e9"], ["--rate-hz 1e+09: ", "accurate up to 200000 Hz"]),
    ],
)
def test_values_refused_before_work(tmp_path, args, needles, fake_figures):
    assert_one_error_line(invoke(*args, "--out", tmp_path / "o") if args[0] != "stiffness"
                          else invoke(*args), *needles)
    assert not (tmp_path / "o").exists()
    assert fake_figures["calls"] == []


# -- reproduce: fake fast figures -------------------------------------------------------

@pytest.fixture
def fake_figures(monkeypatch):
    from matplotlib.figure import Figure

    import flexteleop.figures.registry as reg

    calls: list[str] = []

    def make(name, value):
        def fn(config):
            calls.append(name)
            if name == "fa":  # a figure that reads its shipped scenario, as fig3 does
                from flexteleop.scenarios import load_scenario

                load_scenario("fig3")
            fig = Figure()
            fig.add_subplot().plot([0, 1], [0, value])
            return reg.FigureResult(
                name=name, figure=fig, table={"t_s": np.arange(3.0), "x_m": value * np.ones(3)},
                summary={"value_1": value + config.seed}, report=f"## {name}\n\nvalue {value}.",
                extra_tables={"more": {"k_N_per_m": [1.0, 2.0]}})
        return fn

    from flexteleop.core.registry import Registry

    table: Registry = Registry("figure")
    table.add("fa", make("fa", 1.0), "fake A")
    table.add("fb", make("fb", 2.0), "fake B")
    monkeypatch.setattr(reg, "FIGURES", table)
    return {"calls": calls, "registry": table}


def test_partial_reproduce_keeps_the_other_figures(tmp_path, fake_figures):
    out = tmp_path / "r"
    assert invoke("reproduce", "--out", out, "fa", "fb").exit_code == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["fa"] == {"value_1": 1.0} and first["fb"] == {"value_1": 2.0}
    res = invoke("reproduce", "--out", out, "--seed", "5", "fb")
    assert res.exit_code == 0, res.output
    merged = json.loads((out / "summary.json").read_text())
    assert merged["fa"] == {"value_1": 1.0}  # kept
    assert merged["fb"] == {"value_1": 7.0}  # replaced by the new run (seed 5)
    assert merged["provenance"]["figures"]["fa"]["seed"] == 0
    assert merged["provenance"]["figures"]["fb"]["seed"] == 5
    report = (out / "REPORT.md").read_text()
    assert "## fa" in report and "## fb" in report
    assert report.index("## fa") < report.index("## fb")


def test_a_failing_figure_keeps_summary_consistent(tmp_path, fake_figures, monkeypatch):
    import flexteleop.figures.registry as reg
    from flexteleop.errors import SimulationDivergedError

    def fails(config):
        raise SimulationDivergedError("figure fb diverged", 1.0)

    reg.FIGURES.remove("fb")
    reg.FIGURES.add("fb", fails, "fails")
    out = tmp_path / "r"
    assert_one_error_line(invoke("reproduce", "--out", out, "fa", "fb"), "fb diverged")
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary) == ["fa", "provenance"]
    assert "## fa" in (out / "REPORT.md").read_text()


def test_reproduce_files_record_what_produced_them(tmp_path, fake_figures):
    out = tmp_path / "r"
    assert invoke("reproduce", "--out", out, "--seed", "3", "fa").exit_code == 0
    side = json.loads((out / "fa.json").read_text())
    prov = side["provenance"]
    assert prov["seed"] == 3 and prov["parameters"]["seed"] == 3
    assert prov["command"] == "flexteleop reproduce" and prov["version"]
    assert set(prov["files"]) == {"fa.png", "fa.csv", "fa_more.csv", "fa.json"}
    shipped = (importlib.resources.files("flexteleop.scenarios") / "fig3.toml").read_text()
    assert prov["scenario"] == {"source": "fig3.toml", "toml": shipped}
    from PIL import Image

    with Image.open(out / "fa.png") as im:
        assert json.loads(im.text["Description"])["seed"] == 3
    _every_csv_has_a_sidecar(out)


def _every_csv_has_a_sidecar(out):
    listed = set()
    for j in out.glob("*.json"):
        doc = json.loads(j.read_text())
        listed |= set(doc["provenance"]["files"])
    for f in out.iterdir():
        assert f.name in listed or f.name in {"summary.json", "REPORT.md"}, f.name


# -- run: provenance, umask --------------------------------------------------------------

def test_run_records_scenario_parameters_version_and_seed(tmp_path):
    out = tmp_path / "o"
    res = invoke("run", "fig3", "--out", out, "--duration-s", "0.5", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads((out / "run_fig3.json").read_text())
    prov = summary["provenance"]
    shipped = (importlib.resources.files("flexteleop.scenarios") / "fig3.toml").read_text()
    assert prov["scenario"] == {"source": "fig3.toml", "toml": shipped}
    assert prov["parameters"]["duration_s"] == 0.5
    assert prov["seed"] is None  # a 1-DOF run uses no randomness
    import flexteleop

    assert prov["version"] == flexteleop.__version__
    with np.load(out / "run_fig3.npz") as z:
        assert json.loads(str(z["provenance"])) == prov
    _every_csv_has_a_sidecar(out)


def test_ctr_run_records_the_sensor_seed(tmp_path):
    out = tmp_path / "o"
    res = invoke("run", DATA / "ctr_short.toml", "--out", out)
    assert res.exit_code == 0, res.output
    (j,) = out.glob("*.json")
    prov = json.loads(j.read_text())["provenance"]
    assert isinstance(prov["seed"], int)
    assert prov["scenario"]["toml"] == (DATA / "ctr_short.toml").read_text()


def test_run_files_get_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        res = invoke("run", "fig3", "--out", tmp_path / "o", "--duration-s", "0.2")
    finally:
        os.umask(old)
    assert res.exit_code == 0, res.output
    files = list((tmp_path / "o").iterdir())
    assert len(files) == 4
    for f in files:
        assert stat.S_IMODE(f.stat().st_mode) == 0o640, f


# -- SIGTERM -----------------------------------------------------------------------------

_SLOW_WRITES = textwrap.dedent("""
    import os, sys, time
    import flexteleop.files.atomic as atomic
    phase = sys.argv[1]
    real_write, real_replace = atomic._write_temp, os.replace
    def ours(path):
        return os.sep + "o" + os.sep in str(path)
    def slow_write(tmp, data):
        if phase == "write" and ours(tmp):
            print("temp", flush=True); time.sleep(0.5)
        return real_write(tmp, data)
    def slow_replace(a, b):
        if phase == "rename" and ours(b):
            print("rename", flush=True); time.sleep(0.5)
        return real_replace(a, b)
    atomic._write_temp = slow_write
    atomic.os.replace = slow_replace
    from flexteleop.cli.main import main
    main(sys.argv[2:])
""")


def _run_and_terminate(args, wait_for=None, delay_s=0.0):
    proc = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    if wait_for is not None:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.strip() == wait_for:
                break
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


def test_sigterm_mid_simulation_leaves_nothing(tmp_path):
    out = tmp_path / "o"
    # a long run, so that the signal lands in the simulation whatever the machine's load
    rc, err = _run_and_terminate(["-m", "flexteleop.cli.main", "-q", "run", "fig11",
                                  "--duration-s", "300", "--out", str(out)], delay_s=5.0)
    assert rc == 143, err
    assert err.startswith("error: terminated") and "Traceback" not in err
    assert not out.exists() or list(out.iterdir()) == []


def test_sigterm_while_writing_leaves_no_temp_and_no_csv(tmp_path):
    out = tmp_path / "o"
    rc, err = _run_and_terminate(["-c", _SLOW_WRITES, "write", "-q", "run", "fig3", "--out",
                                  str(out), "--duration-s", "0.2"], wait_for="temp")
    assert rc == 143, err
    assert "Traceback" not in err
    assert list(out.iterdir()) == []  # hidden *.tmp files included


def test_sigterm_while_renaming_commits_the_whole_group(tmp_path):
    out = tmp_path / "o"
    rc, err = _run_and_terminate(["-c", _SLOW_WRITES, "rename", "-q", "run", "fig3", "--out",
                                  str(out), "--duration-s", "0.2"], wait_for="rename")
    assert rc == 143, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["run_fig3.csv", "run_fig3.json", "run_fig3.npz", "run_fig3.png"]
    json.loads((out / "run_fig3.json").read_text())
