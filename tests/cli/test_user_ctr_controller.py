"""A CTR controller defined outside the package, named in a scenario file as
``package.module:ClassName`` (never registered).

Its law is the paper's eq. (19) controller with the force on the master doubled, so the
operator feels exactly twice the proposed controller's ``fs`` on the same run (the
master is a position source, so the motion is the same).
"""

import textwrap
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli

MODULE = textwrap.dedent('''
    import dataclasses

    from flexteleop.ctr.controllers import PositionExchangeCtrController

    class DoubleFeel(PositionExchangeCtrController):
        def step(self, reading, master):
            cmd = super().step(reading, master)
            return dataclasses.replace(cmd, master_force=2.0 * cmd.master_force)
''')
SHORT = (Path(__file__).parents[1] / "data" / "ctr_short.toml").read_text()


def _run(tmp_path: Path, name: str, text: str) -> dict[str, np.ndarray]:
    f = tmp_path / f"{name}.toml"
    f.write_text(text.replace('name = "ctr_short"', f'name = "{name}"'))
    r = CliRunner().invoke(cli, ["--quiet", "run", str(f), "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    with np.load(tmp_path / "out" / f"run_{name}.npz") as data:
        return {k: data[k] for k in ("fs_x_N", "fs_z_N", "q_z_m")}


def test_scenario_names_a_users_ctr_controller(tmp_path, monkeypatch):
    (tmp_path / "mylab_ctr.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    assert '[controller]\nname = "proposed"' in SHORT  # the file this test edits
    base = _run(tmp_path, "base", SHORT)
    mine = _run(tmp_path, "mine", SHORT.replace(
        '[controller]\nname = "proposed"', '[controller]\nname = "mylab_ctr:DoubleFeel"'))
    np.testing.assert_array_equal(mine["q_z_m"], base["q_z_m"])
    np.testing.assert_allclose(mine["fs_z_N"], 2.0 * base["fs_z_N"], rtol=1e-12, atol=0.0)


def test_an_unknown_ctr_controller_is_named(tmp_path):
    import tomllib

    from flexteleop.errors import ScenarioError
    from flexteleop.scenarios import parse_scenario

    data = tomllib.loads(SHORT.replace('[controller]\nname = "proposed"',
                                       '[controller]\nname = "nosuch.mod:X"'))
    with pytest.raises(ScenarioError, match=r"\[controller\] name: .*nosuch.mod:X"):
        parse_scenario(data)
