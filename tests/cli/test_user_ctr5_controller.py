"""A 5-DOF controller defined outside the package, named in a ctr5 scenario file as
``package.module:ClassName`` (never registered), and run from the CLI.

Its law is the paper's eq. (19) controller with the force on the master doubled, so the
operator feels exactly twice the proposed controller's ``fs`` on the same run (the master
is a position source, so the motion is the same).
"""

import textwrap
import tomllib
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli
from flexteleop.errors import ScenarioError
from flexteleop.scenarios import parse_scenario

MODULE = textwrap.dedent('''
    import dataclasses

    from flexteleop.ctr5.controllers import Ctr5PositionExchange

    class DoubleFeel5(Ctr5PositionExchange):
        def step(self, reading, master):
            cmd = super().step(reading, master)
            return dataclasses.replace(cmd, master_force=2.0 * cmd.master_force)
''')
SHIPPED = (files("flexteleop.scenarios") / "ctr5.toml").read_text().replace(
    "duration_s = 3.2", "duration_s = 0.03")


def _run(tmp_path: Path, name: str, text: str) -> dict[str, np.ndarray]:
    f = tmp_path / f"{name}.toml"
    f.write_text(text.replace('name = "ctr5"', f'name = "{name}"', 1))
    r = CliRunner().invoke(cli, ["--quiet", "run", str(f), "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    with np.load(tmp_path / "out" / f"run_{name}.npz") as data:
        return {k: data[k] for k in ("fs_x_N", "fs_z_N", "q_z_m")}


def test_ctr5_scenario_names_a_users_controller(tmp_path, monkeypatch):
    (tmp_path / "mylab_ctr5.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert 'duration_s = 0.03' in SHIPPED and '[controller]\nname = "proposed"' in SHIPPED
    base = _run(tmp_path, "base", SHIPPED)
    mine = _run(tmp_path, "mine", SHIPPED.replace(
        '[controller]\nname = "proposed"', '[controller]\nname = "mylab_ctr5:DoubleFeel5"'))
    np.testing.assert_array_equal(mine["q_z_m"], base["q_z_m"])
    assert np.any(base["fs_z_N"] != 0.0)
    np.testing.assert_allclose(mine["fs_z_N"], 2.0 * base["fs_z_N"], rtol=1e-12, atol=0.0)


def test_an_unknown_ctr5_controller_is_named():
    data = tomllib.loads(SHIPPED.replace('[controller]\nname = "proposed"',
                                         '[controller]\nname = "nosuch.mod:X"'))
    with pytest.raises(ScenarioError, match=r"\[controller\] name: .*nosuch.mod:X"):
        parse_scenario(data)
