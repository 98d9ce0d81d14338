"""A controller defined outside the package, named ``package.module:ClassName``.

It is never registered: the CLI and scenario files import it by path. Its law is the
proposed controller with the slave force scaled by 1/2, so its steady state is known in
closed form: the slave loop gain kc3 halves, ``1/kt = 1/kc1 + 1/(ke (1 + 2 kl/kc3))``.
"""

import json
import textwrap

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main

MODULE = textwrap.dedent('''
    from flexteleop.onedof.controllers import ProposedController

    class HalfSlave(ProposedController):
        name = "half-slave"

        def _ct_output(self, xi, meas):
            fm, fs = super()._ct_output(xi, meas)
            return fm, 0.5 * fs

        def _tick(self, mem, y):
            u, new = super()._tick(mem, y)
            return u * [1.0, 0.5], new
''')

PATH = "mylab_controllers:HalfSlave"
KC1, KC3, KL, KE = 5000.0, 300.0, 200.0, 500.0
KT = 1.0 / (1.0 / KC1 + 1.0 / (KE * (1.0 + KL / (0.5 * KC3))))


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "mylab_controllers.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_cli_analysis_and_stiffness_take_a_users_class(user_module):
    r = CliRunner().invoke(cli, ["analyze", "transparency", "--controller", PATH, "--json",
                                 "--n-omega", "40"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["kt_dc_N_per_m"] == pytest.approx(KT, rel=1e-9)
    r = CliRunner().invoke(cli, ["stiffness", "--controller", PATH, "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["simulated_N_per_m"] == pytest.approx(KT, rel=1e-5)


def test_scenario_file_names_a_users_class(user_module):
    scenario = user_module / "press.toml"
    scenario.write_text(textwrap.dedent(f'''
        [scenario]
        name = "press"
        duration_s = 30.0
        output_dt_s = 0.01
        [controller]
        name = "{PATH}"
        rate_hz = 20000.0
        [environment]
        type = "spring"
        ke = {KE}
        [operator]
        type = "constant"
        value = 1.0
    '''))
    out = user_module / "out"
    r = CliRunner().invoke(cli, ["run", str(scenario), "--out", str(out), "--json"])
    assert r.exit_code == 0, r.output
    import numpy as np
    with np.load(out / "run_press.npz") as data:
        assert data["fh_N"][-1] / data["p_m"][-1] == pytest.approx(KT, rel=1e-6)


def test_a_path_that_does_not_import_is_a_clear_error(user_module, capsys):
    with pytest.raises(SystemExit) as info:
        main(["--quiet", "analyze", "transparency", "--controller", "nosuch.mod:X"])
    assert info.value.code == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "nosuch.mod:X" in err and "Traceback" not in err
