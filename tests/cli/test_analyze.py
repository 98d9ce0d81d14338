"""``flexteleop analyze`` subcommands: JSON keys, files, errors."""

import json

import numpy as np
from click.testing import CliRunner

from flexteleop.cli.main import cli, main


def run(args):
    r = CliRunner().invoke(cli, ["--quiet", "analyze", *args])
    return r


def test_transparency_json_keys_and_dc_value():
    r = run(["transparency", "--controller", "conventional", "--json", "--n-omega", "50"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert len(d["omega_rad_s"]) == len(d["zt_magnitude_N_per_m"]) == 50
    assert d["bandwidth_rad_s"] > 0
    # |Zt| at the lowest frequency ≈ kt = 1/(1/kc1 + 1/kl + 1/ke)
    np.testing.assert_allclose(d["zt_magnitude_N_per_m"][0], 1 / (1 / 5000 + 1 / 200 + 1 / 500),
                               rtol=1e-3)


def test_transparency_param_override_and_digital(tmp_path):
    r = run(["transparency", "--controller", "feedforward", "--param", "ke=1000",
             "--param", "kc1=2000", "--rate-hz", "20000", "--json", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    np.testing.assert_allclose(d["kt_dc_N_per_m"], 1 / (1 / 2000 + 1 / 1000))
    assert (tmp_path / "analyze_transparency.png").stat().st_size > 0
    header = (tmp_path / "analyze_transparency.csv").read_text().splitlines()[0]
    assert header.startswith("omega_rad_s,zt_magnitude_N_per_m")


def test_passivity_json():
    r = run(["passivity", "--controller", "conventional", "--json", "--n-omega", "80"])
    d = json.loads(r.output)
    assert {"omega_rad_s", "eta", "absolutely_stable", "violations"} <= set(d)
    assert d["absolutely_stable"] is True and d["violations"] == []
    r = run(["passivity", "--controller", "proposed", "--json", "--n-omega", "80"])
    d = json.loads(r.output)
    assert d["absolutely_stable"] is False
    # null upper end: a band open to ω → ∞ (all-frequency verdict)
    assert all(len(b) == 2 and (b[1] is None or b[0] < b[1]) for b in d["violations"])
    assert d["violations"][0][0] == 0.0 and d["violations"][-1][1] is None
    assert d["verdict_range_rad_s"] == [0.0, None]


def test_stability_map_and_palpation_write_files(tmp_path):
    r = run(["stability-map", "--n", "6", "--n-omega", "30", "--out", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert np.array(d["stable"]).shape == (6, 6)
    assert (tmp_path / "analyze_stability_map.csv").exists()
    r = run(["palpation", "--n-sites", "5", "--out", str(tmp_path), "--json"])
    d = json.loads(r.output)
    assert set(d["detectable"]) == {"proposed", "conventional", "feedforward"}
    assert (tmp_path / "analyze_palpation.png").exists()


def test_digital_stability_json():
    r = run(["digital-stability", "--controller", "conventional", "--rates-hz", "2000,20000",
             "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["ke_max_N_per_m"]["conventional"][0] == 0.0


def test_errors_exit_nonzero(capsys):
    for args in (["transparency", "--controller", "nope"],
                 ["transparency", "--param", "kl=-3"],
                 ["passivity", "--omega-min", "10", "--omega-max", "1"],
                 ["transparency", "--rate-hz", "1000", "--delay-s", "0.0015"],
                 ["stability-map", "--x", "kzz"]):
        try:
            main(["--quiet", "analyze", *args])
        except SystemExit as exc:
            assert exc.code == 1, args
        else:  # pragma: no cover
            raise AssertionError(f"no error for {args}")
        assert "error:" in capsys.readouterr().err
