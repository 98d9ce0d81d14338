"""``flexteleop stiffness``: text and JSON output, and bad input."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main
from flexteleop.onedof.analysis.steady_state import (
    conventional_transmitted_stiffness,
    proposed_transmitted_stiffness,
)


def _json(args):
    res = CliRunner().invoke(cli, ["--quiet", "stiffness", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def test_json_proposed_with_overrides():
    out = _json(["--controller", "proposed", "--param", "kl=400", "--param", "ke=800"])
    want = proposed_transmitted_stiffness(5000.0, 300.0, 400.0, 800.0)
    assert out["analytic_N_per_m"] == pytest.approx(want, rel=1e-12)
    assert out["simulated_N_per_m"] == pytest.approx(want, rel=1e-6)
    assert out["force_ratio"] == pytest.approx(1 + 400 / 300, rel=1e-6)
    assert out["params"]["ke"] == 800.0


def test_json_conventional_digital():
    out = _json(["--controller", "conventional", "--param", "c2=2", "--rate-hz", "20000"])
    want = conventional_transmitted_stiffness(5000.0, 200.0, 500.0)
    assert out["simulated_N_per_m"] == pytest.approx(want, rel=1e-5)
    assert out["force_ratio"] == pytest.approx(1.0, rel=1e-5)


def test_text_output():
    res = CliRunner().invoke(cli, ["--quiet", "stiffness"])
    assert res.exit_code == 0
    # eq. (8) / kt formula at the paper's values, written out independently of the code
    kt = 1.0 / (1.0 / 5000.0 + 1.0 / (500.0 * (1.0 + 200.0 / 300.0)))
    assert "kt analytic" in res.output and f"{kt:.3f} N/m" in res.output


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--param", "kx=1"], "unknown parameter 'kx'"),
     (["--param", "ke=-1"], "--param ke=-1: must be > 0"),
     (["--param", "kl=nan"], "--param kl=nan: must be finite"),
     (["--param", "kl"], "expected NAME=VALUE"),
     (["--controller", "pid"], "unknown controller 'pid'"),
     (["--rate-hz", "1000"], "diverged")],
)
def test_bad_input_exits_nonzero_naming_the_cause(args, message, capsys):
    with pytest.raises(SystemExit) as info:
        main(["-q", "stiffness", *args])
    out = capsys.readouterr()
    assert info.value.code == 1
    assert message in out.err
    assert out.out == ""


def test_bad_input_in_a_real_process():
    proc = subprocess.run([sys.executable, "-m", "flexteleop.cli.main", "-q", "stiffness",
                           "--param", "m=0", "--json"], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 1
    assert "error: --param m=0: must be > 0" in proc.stderr and proc.stdout == ""
