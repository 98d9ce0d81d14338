"""``flexteleop run ctr5``: files, JSON summary keys, clean failure on a bad file."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from flexteleop.cli.main import cli, main


def test_ctr5_run_by_name(tmp_path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["--quiet", "run", "ctr5", "--duration-s", "0.02",
                                   "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert sorted(p.name for p in out.iterdir()) == [
        "run_ctr5.csv", "run_ctr5.json", "run_ctr5.npz", "run_ctr5.png"]
    assert summary["kind"] == "ctr5" and summary["n_ticks"] == 21
    for key in ("rms_tracking_error_m", "max_tracking_error_m", "final_tip_error_m",
                "settling_time_s"):
        assert key in summary
    header = (out / "run_ctr5.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and "alpha_1_rad" in header and "beta_2_3_m" in header


def test_ctr5_run_bad_file_fails_cleanly(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nkind = "ctr5"\nname = "bad"\nduration_s = 1.0\n'
                   '[robot]\nname = "fig5"\njoints = [0, 0, 0, -0.17]\n'
                   '[master]\nstep = [0, 0, 0]\n')
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and "[robot] joints" in err
    assert not out.exists()


def test_ctr5_run_huge_duration_is_refused(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from importlib.resources import files

    src = (files("flexteleop.scenarios") / "ctr5.toml").read_text()
    assert "duration_s = 3.2" in src
    bad = tmp_path / "long.toml"
    bad.write_text(src.replace("duration_s = 3.2", "duration_s = 1e9"))
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(bad), "--out", str(out)])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and "duration_s" in err and "internal" not in err
    assert not out.exists()


def test_ctr5_zero_plane_normal_names_the_key(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    bad = tmp_path / "plane.toml"
    bad.write_text('[scenario]\nkind = "ctr5"\nname = "bad"\nduration_s = 0.01\n'
                   '[robot]\nname = "fig5"\njoints = [0, 0, 0, -0.05, -0.05]\n'
                   '[master]\nstep = [0, 0, 0]\n'
                   '[environment]\ntype = "plane"\npoint = [0, 0, 0.1]\nnormal = [0, 0, 0]\n')
    with pytest.raises(SystemExit) as info:
        main(["-q", "run", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert info.value.code == 1
    assert err.startswith("error: ") and "[environment] normal" in err
