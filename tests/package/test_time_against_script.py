"""scripts/time_against.py (the demo and suite timing against an earlier revision): its
arguments are checked before anything runs. The timings themselves are not tested."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "time_against.py"


def test_the_script_refuses_bad_rounds_before_running_anything(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "--rounds", "0"],
                          capture_output=True, text=True, check=False, cwd=tmp_path)
    assert proc.returncode == 2 and "--rounds must be >= 1" in proc.stderr
    assert not list(tmp_path.iterdir())  # no log, no worktree


def test_the_script_documents_both_ratios():
    proc = subprocess.run([sys.executable, str(SCRIPT), "--help"], capture_output=True,
                          text=True, check=True)
    assert "--only {demo,test}" in proc.stdout and "--warmup" in proc.stdout
