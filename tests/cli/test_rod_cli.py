"""``flexteleop rod`` command."""

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main


def _run(args):
    return CliRunner().invoke(cli, ["rod", *args])


def test_json_tip_of_pure_moment_arc():
    # pure end moment M about x on a straight rod: arc of curvature M/EI bending to −y
    res = _run(["--length", "0.1", "--stiffness", "0.02,0.02,0.01", "--tip-force", "0,0,0",
                "--tip-moment", "0.3,0,0", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    k = 0.3 / 0.02
    expected = [0.0, -(1 - np.cos(k * 0.1)) / k, np.sin(k * 0.1) / k]
    assert np.allclose(out["tip_position_m"], expected, atol=1e-10)
    R = np.array(out["tip_rotation"])
    assert R.shape == (3, 3) and np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert out["converged"] is True and "iterations" in out


def test_precurved_unloaded_text_output_and_one_pass():
    res = _run(["--length", "0.05", "--stiffness", "3e-4,3e-4,3e-4", "--precurvature", "0,10,0",
                "--tip-force", "0,0,0", "--method", "one-pass"])
    assert res.exit_code == 0, res.output
    assert "tip position [m]" in res.output and "one_pass" in res.output


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--length", "0", "--stiffness", "1,1,1", "--tip-force", "0,0,0"], "--length"),
        (["--length", "nan", "--stiffness", "1,1,1", "--tip-force", "0,0,0"], "--length"),
        (["--length", "1", "--stiffness", "1,-1,1", "--tip-force", "0,0,0"], "--stiffness"),
        (["--length", "1", "--stiffness", "1,1", "--tip-force", "0,0,0"], "--stiffness"),
        (["--length", "1", "--stiffness", "1,1,1", "--tip-force", "0,inf,0"], "--tip-force"),
        (["--length", "1", "--stiffness", "1,1,1", "--tip-force", "0,0,0", "--nodes", "1"],
         "--nodes"),
        (["--length", "1", "--stiffness", "1,1,1", "--tip-force", "0,0,0",
          "--tip-moment", "1,2"], "--tip-moment"),
    ],
)
def test_bad_input_exits_nonzero_with_message(args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["rod", *args])
    assert exc.value.code == 1
    assert needle in capsys.readouterr().err


def test_subprocess_entry_point():
    proc = subprocess.run(
        [sys.executable, "-m", "flexteleop.cli.main", "rod", "--length", "1", "--stiffness",
         "1,1,1", "--tip-force", "0,1,0", "--json"],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    # Bisshopp & Drucker (1945), P L²/EI = 1: δ_v / L = 0.30172
    assert out["tip_position_m"][1] == pytest.approx(0.30172, abs=1e-5)


def test_one_pass_json_is_approximate_not_converged():
    res = _run(["--length", "0.1", "--stiffness", "3e-4,3e-4,2.3e-4", "--tip-force", "0.5,0,0",
                "--method", "one-pass", "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["converged"] is False and out["status"] == "approximate"
    assert out["residual_rad"] > 0.1
    assert "warning: rod solution is approximate" in res.stderr


def test_large_tip_force_json_on_the_branch():
    res = _run(["--length", "0.1", "--stiffness", "3e-4,3e-4,2.3e-4", "--tip-force", "2,0,0",
                "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    # Bisshopp & Drucker elastica, α = P L²/EI = 66.7: δ_v / L = 0.928256 (tests/oracles)
    from tests.oracles.elastica import elastica_tip

    assert out["tip_position_m"][0] / 0.1 == pytest.approx(elastica_tip(2 * 0.01 / 3e-4)[0],
                                                           rel=2e-5)
    assert out["status"] == "converged" and out["stable"] is True
    for key in ("tip_position_m", "tip_rotation", "base_force_N", "base_moment_N_m", "method",
                "converged", "iterations", "residual_rad", "n_integrations", "n_nodes",
                "message", "stability_index", "n_continuation_steps"):
        assert key in out


def test_compression_beyond_euler_is_flagged_unstable():
    # Euler load π² EI / (4 L²) = 0.074 N; 1 N is 13.5 times it
    res = _run(["--length", "0.1", "--stiffness", "3e-4,3e-4,2.3e-4", "--tip-force", "0,0,-1",
                "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["status"] == "unstable" and out["stable"] is False
    assert out["stability_index"] == 4  # beyond the 2nd critical load 9 π² EI/(4 L²)
    assert "warning: rod solution is unstable" in res.stderr


def test_nodes_that_cannot_fit_are_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["rod", "--length", "1", "--stiffness", "1,1,1", "--tip-force", "0,0,0",
              "--nodes", "1000000000"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "--nodes" in err and "1000000" in err and "Traceback" not in err
