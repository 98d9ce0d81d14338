"""Campaigns on a 2-worker LocalCluster: rows, resume, failed rows, a killed worker."""

from __future__ import annotations

import json
import re
from pathlib import Path

# dask[distributed] and pyarrow are required dependencies (pyproject.toml): a broken
# install must fail these tests, not skip them
import distributed  # noqa: F401
import pyarrow.parquet as pq
import pytest

from flexteleop.campaigns import load_campaign, run_campaign, run_case
from flexteleop.cli.main import main
from flexteleop.onedof.analysis.steady_state import analytic_steady_state
from flexteleop.onedof.params import TeleoperatorParams

PAPER = TeleoperatorParams.paper()

KES = [100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0]


def _campaign_file(tmp_path, runner_options=None, kes=KES, name="small"):
    runner = ""
    if runner_options is not None:
        opts = ", ".join(f"{k} = {json.dumps(v)}" for k, v in runner_options.items())
        runner = f'runner = "tests.campaigns._faulty:runner"\nrunner_options = {{ {opts} }}\n'
    text = f"""
[campaign]
name = "{name}"
scenario = "fig3"
metrics = ["stable_bool", "felt_stiffness_N_per_m", "tracking_rms_m", "tracking_final_m"]
{runner}
[fixed]
"scenario.duration_s" = 30.0
"scenario.output_dt_s" = 0.005
operator = {{ type = "constant", value = 1.0 }}

[axes]
"environment.ke" = {kes}
"params.kc3" = [300.0, 600.0]
"""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def client():
    import dask

    from flexteleop.campaigns._execute import _Client

    # The campaign's own LocalCluster (processes, one thread each), with one retry after
    # a worker death (default 3) so that the always-killing case gives up sooner.
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        conn = _Client(None, 2)
    yield conn.client
    conn.close()


def test_local_cluster_workers_are_single_threaded_processes(client):
    import os

    info = client.scheduler_info(n_workers=-1)["workers"]
    assert len(info) == 2 and all(w["nthreads"] == 1 for w in info.values())
    env = client.run(lambda: {k: os.environ.get(k) for k in
                              ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")})
    assert all(set(e.values()) == {"1"} for e in env.values())
    pids = client.run(os.getpid)
    assert os.getpid() not in pids.values() and len(set(pids.values())) == 2


def _table(summary):
    return pq.read_table(summary.table).to_pylist()


def test_all_rows_present_and_resume_skips_everything(client, tmp_path):
    camp = load_campaign(_campaign_file(tmp_path))
    out = tmp_path / "out"
    s1 = run_campaign(camp, out, scheduler=client)
    rows = _table(s1)
    assert (s1.cases, s1.done, s1.failed, s1.skipped) == (12, 12, 0, 0)
    assert [r["index"] for r in rows] == list(range(12))
    assert len({r["case_id"] for r in rows}) == 12
    assert all(r["status"] == "ok" and r["stable_bool"] for r in rows)
    for r in rows:
        # a 1 N hold settles to the closed-form steady state (p - q2 per newton)
        ss = analytic_steady_state(PAPER.with_overrides({"kc3": r["params.kc3"]}),
                                   r["environment.ke"], "proposed")
        assert r["tracking_final_m"] == pytest.approx(ss.p_m_per_N - ss.q2_m_per_N, rel=1e-3)
        assert r["felt_stiffness_N_per_m"] is None  # no slope under a held force
        # the worker's row is the row of the same case run here
        local = run_case(camp.cases()[r["index"]])
        assert local["tracking_rms_m"] == pytest.approx(r["tracking_rms_m"], rel=1e-12)
    s2 = run_campaign(camp, out, scheduler=client)
    assert (s2.cases, s2.done, s2.failed, s2.skipped, s2.n_tasks) == (12, 12, 0, 12, 0)
    assert _table(s2) == rows
    # the CSV beside it has a header and one line per case
    assert len(s1.csv.read_text().splitlines()) == 13


def test_max_cases_then_full_run_adds_only_the_missing(client, tmp_path):
    camp = load_campaign(_campaign_file(tmp_path))
    out = tmp_path / "out"
    s1 = run_campaign(camp, out, scheduler=client, max_cases=5)
    assert (s1.cases, s1.done, s1.skipped) == (5, 5, 0)
    s2 = run_campaign(camp, out, scheduler=client)
    assert (s2.cases, s2.done, s2.skipped) == (12, 12, 5)
    rows = _table(s2)
    assert sorted(r["index"] for r in rows) == list(range(12))


def test_a_crash_between_compaction_and_cleanup_duplicates_no_row(client, tmp_path):
    import shutil

    camp = load_campaign(_campaign_file(tmp_path))
    out = tmp_path / "out"
    run_campaign(camp, out, scheduler=client, max_cases=7)
    (part,) = sorted((out / "parts").glob("part-*.parquet"))  # compacted
    # a crash after the compacted part was written, before the old parts went: the same
    # rows twice, and a half-written temporary file
    shutil.copy(part, out / "parts" / "part-00000099-b.parquet")
    (out / "parts" / ".part-00000100-b.parquet.x.tmp").write_bytes(b"PAR1 trunc")
    s = run_campaign(camp, out, scheduler=client)
    rows = _table(s)
    assert (s.cases, s.done, s.skipped) == (12, 12, 7)
    assert sorted(r["index"] for r in rows) == list(range(12))
    assert len({r["case_id"] for r in rows}) == 12


def test_a_case_that_raises_is_a_failed_row(client, tmp_path):
    camp = load_campaign(_campaign_file(tmp_path, {"raise_ke": 400.0}))
    s = run_campaign(camp, tmp_path / "out", scheduler=client)
    rows = _table(s)
    assert (s.cases, s.done, s.failed) == (12, 10, 2)
    bad = [r for r in rows if r["status"] == "failed"]
    assert {r["environment.ke"] for r in bad} == {400.0}
    assert all("RuntimeError: deliberate failure" in r["error"] for r in bad)
    assert all(r["stable_bool"] is None for r in bad)
    assert all(r["error"] == "" for r in rows if r["status"] == "ok")


def test_a_killed_worker_loses_no_row_and_duplicates_none(client, tmp_path):
    marker = tmp_path / "killed"
    camp = load_campaign(_campaign_file(tmp_path, {"kill_ke": 1600.0, "marker": str(marker)}))
    s = run_campaign(camp, tmp_path / "out", scheduler=client)
    assert marker.exists()  # a worker did die
    rows = _table(s)
    assert (s.cases, s.done, s.failed) == (12, 12, 0)
    assert sorted(r["index"] for r in rows) == list(range(12))
    assert len({r["case_id"] for r in rows}) == 12
    assert all(r["status"] == "ok" for r in rows)
    killed = [r for r in rows if r["environment.ke"] == 1600.0]
    assert all(r["worker"].split(":")[1] != marker.read_text() for r in killed)


def test_cli_json_against_a_scheduler_address(client, tmp_path, capsys):
    path = _campaign_file(tmp_path, kes=[100.0, 1000.0])
    out = tmp_path / "out"
    address = client.scheduler.address
    main(["-q", "campaign", str(path), "--out", str(out), "--scheduler", address, "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc == {"cases": 4, "done": 4, "failed": 0, "skipped": 0,
                   "table": str(out / "results.parquet")}
    main(["campaign", "plot", str(out), "--metric", "tracking_rms_m", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert (doc["x"], doc["y"]) == ("environment.ke", "params.kc3")
    png = out / "tracking_rms_m__environment-ke__params-kc3.png"
    assert doc["png"] == str(png) and png.read_bytes()[:4] == b"\x89PNG"


def _runs(log):
    """The distinct (ke, kc3) cases that ran (the warm-up reruns a case on each worker)."""
    return {tuple(float(v) for v in line.split()) for line in log.read_text().splitlines()}


def test_retry_failed_reruns_exactly_the_failed_rows_and_a_plain_rerun_keeps_them(
        client, tmp_path):
    marker, log = tmp_path / "fixed", tmp_path / "runs.txt"
    camp = load_campaign(_campaign_file(tmp_path, {"raise_once_ke": 400.0,
                                                   "marker": str(marker), "run_log": str(log)}))
    out = tmp_path / "out"
    s1 = run_campaign(camp, out, scheduler=client)
    assert (s1.cases, s1.done, s1.failed) == (12, 10, 2)
    assert len(_runs(log)) == 12
    rows1 = _table(s1)
    failed_ids = {r["case_id"] for r in rows1 if r["status"] == "failed"}
    assert {r["environment.ke"] for r in rows1 if r["case_id"] in failed_ids} == {400.0}
    marker.write_text("")  # the cause of the failure is gone
    # without retry_failed: nothing runs, the failed rows stay as they were
    log.write_text("")
    s2 = run_campaign(camp, out, scheduler=client)
    assert (s2.done, s2.failed, s2.skipped, s2.n_tasks) == (10, 2, 12, 0)
    assert log.read_text() == ""
    assert _table(s2) == rows1
    # with retry_failed: exactly the two failed cases run again, and now succeed
    s3 = run_campaign(camp, out, scheduler=client, retry_failed=True)
    assert _runs(log) == {(400.0, 300.0), (400.0, 600.0)}
    assert (s3.cases, s3.done, s3.failed, s3.skipped) == (12, 12, 0, 10)
    rows3 = _table(s3)
    assert sorted(r["index"] for r in rows3) == list(range(12))
    assert all(r["status"] == "ok" and r["error"] == "" for r in rows3)
    # the ok rows are the very rows of the first run (not recomputed)
    ok1 = {r["case_id"]: r for r in rows1 if r["case_id"] not in failed_ids}
    assert {r["case_id"]: r for r in rows3 if r["case_id"] in ok1} == ok1


def test_tables_and_plots_carry_the_provenance_of_the_command(client, tmp_path, capsys):
    from PIL import Image

    import flexteleop

    path = _campaign_file(tmp_path, kes=[100.0, 1000.0])
    out = tmp_path / "out"
    main(["-q", "campaign", str(path), "--out", str(out), "--scheduler",
          client.scheduler.address, "--json"])
    capsys.readouterr()
    parquets = [out / "results.parquet", *sorted((out / "parts").glob("*.parquet"))]
    blocks = [json.loads(pq.read_schema(f).metadata[b"provenance"]) for f in parquets]
    for name in ("campaign.json", "summary.json"):  # the CSV's sidecars
        blocks.append(json.loads((out / name).read_text())["provenance"])
    for prov in blocks:
        assert prov["version"] == flexteleop.__version__
        assert prov["command"] == "flexteleop campaign run"
        assert prov["parameters"]["file_or_name"] == str(path)
        assert prov["parameters"]["out_dir"] == str(out)
        assert prov["scenario"]["toml"] == path.read_text()  # the input, verbatim
        assert prov["scenario"]["base_scenario"] == "fig3.toml" and prov["seed"] == 0
        assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", prov["created_utc"])
    main(["-q", "campaign", "plot", str(out), "--metric", "tracking_rms_m", "--json"])
    png = Path(json.loads(capsys.readouterr().out)["png"])
    with Image.open(png) as im:
        text = dict(im.text)
    assert text["Software"] == f"flexteleop {flexteleop.__version__}"
    prov = json.loads(text["Description"])
    assert prov["command"] == "flexteleop campaign plot" and prov["files"] == [png.name]
    assert prov["scenario"]["toml"] == path.read_text()
    assert prov["parameters"]["metric"] == "tracking_rms_m" and prov["parameters"]["rows"] == 4


def test_a_campaign_whose_every_case_failed_does_not_exit_0(client, tmp_path, capsys):
    path = _campaign_file(tmp_path, {"raise_ke": 100.0}, kes=[100.0])
    with pytest.raises(SystemExit) as exc:
        main(["-q", "campaign", str(path), "--out", str(tmp_path / "out"), "--scheduler",
              client.scheduler.address])
    assert exc.value.code == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: all 2 cases failed; the first: RuntimeError: deliberate failure "
                   "of this case"]
    # one good case among failed ones is a result: exit 0
    path = _campaign_file(tmp_path, {"raise_ke": 100.0}, kes=[100.0, 200.0], name="mixed")
    main(["-q", "campaign", str(path), "--out", str(tmp_path / "mixed"), "--scheduler",
          client.scheduler.address])
    assert "2 failed" in capsys.readouterr().out


# Last: it leaves workers restarting.
def test_a_case_that_always_kills_its_worker_is_a_failed_row(client, tmp_path):
    camp = load_campaign(_campaign_file(tmp_path, {"always_kill_ke": 200.0},
                                        kes=[100.0, 200.0, 400.0, 800.0]))
    s = run_campaign(camp, tmp_path / "out", scheduler=client)
    rows = _table(s)
    assert (s.cases, s.done, s.failed) == (8, 6, 2)
    assert sorted(r["index"] for r in rows) == list(range(8))
    bad = [r for r in rows if r["status"] == "failed"]
    assert {r["environment.ke"] for r in bad} == {200.0}
    assert all("KilledWorker" in r["error"] for r in bad)

