"""A campaign stopped by a signal: one line saying what was kept, 130/143, no traceback,
no process left behind, and the kept rows are really in the folder.

The command runs in its own session, as at a terminal: SIGINT goes to the whole process
group (what Ctrl-C does, so the Dask workers receive it too), SIGTERM to the command
only (what ``kill`` does). Every wait is bounded.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

from flexteleop.campaigns import load_campaign
from flexteleop.campaigns._table import read_parts

SRC = Path(__file__).resolve().parents[2] / "src"
N_CASES = 400  # ~0.1 s each: far more than finish before the signal

CAMPAIGN = f"""
[campaign]
name = "sig"
scenario = "fig3"
metrics = ["stable_bool", "tracking_rms_m"]
[fixed]
"scenario.duration_s" = 5.0
operator = {{ type = "constant", value = 1.0 }}
[axes]
"environment.ke" = {{ log = {{ start = 10.0, stop = 1e4, num = {N_CASES // 4} }} }}
"params.kc3" = [300.0, 600.0, 900.0, 1200.0]
"""


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "to_group", "status", "what"), [
    (signal.SIGINT, True, 130, "interrupted (SIGINT)"),
    (signal.SIGTERM, False, 143, "terminated (SIGTERM)"),
])
def test_a_signal_ends_the_campaign_with_one_line_naming_what_was_kept(
        tmp_path, sig, to_group, status, what):
    path = tmp_path / "sig.toml"
    path.write_text(CAMPAIGN)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    env.pop("FLEXTELEOP_TRACEBACK", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexteleop.cli.main", "campaign", str(path), "--out",
         str(out), "--workers", "2"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 300.0  # cluster start and first compile included
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / "parts").glob("part-*.parquet"))) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the campaign ended before the signal"
        if to_group:
            os.killpg(proc.pid, sig)
        else:
            proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate(timeout=30)
    assert proc.returncode == status, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    m = re.fullmatch(rf"error: {re.escape(what)}: (\d+) of {N_CASES} cases kept in "
                     rf"{re.escape(str(out / 'parts'))}; rerun the same command to resume",
                     lines[0])
    assert m, lines[0]
    # the count is what the folder holds: rows of this campaign's cases, each once
    rows, _ = read_parts(out)
    ids = {c.id for c in load_campaign(path).cases()}
    assert 0 < int(m.group(1)) == len(rows) < N_CASES and set(rows) <= ids
    assert "Traceback" not in stderr + stdout
    # the LocalCluster is gone with the command: no worker or nanny outlives it
    deadline = time.monotonic() + 20.0
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group_alive(proc.pid)
