"""``flexteleop campaign`` checks before it works: the plot's folder, the campaign file."""

from __future__ import annotations

import sys

import pytest

from flexteleop.cli.main import main


def _error_of(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    return lines[0]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc is Linux's")
def test_plot_refuses_an_unwritable_folder_before_reading_anything(capsys):
    # /proc/self exists but takes no file: the check of the folder comes first (reading
    # it would say "holds no campaign results")
    line = _error_of(["campaign", "plot", "/proc/self"], capsys)
    assert "DIRECTORY" in line and "holds no campaign results" not in line


def test_plot_checks_the_folder_before_it_computes(tmp_path, monkeypatch, capsys):
    from flexteleop.errors import ParameterError

    def refuse(path, name="--out"):
        raise ParameterError(name, f"{path} cannot be written (read-only)")

    def must_not_run(*args, **kwargs):
        raise AssertionError("computed before the folder was checked")

    monkeypatch.setattr("flexteleop.files.check_output_dir", refuse)
    monkeypatch.setattr("flexteleop.campaigns.campaign_plot_data", must_not_run)
    line = _error_of(["campaign", "plot", str(tmp_path)], capsys)
    assert "DIRECTORY" in line and "read-only" in line


def test_a_rate_every_case_would_refuse_is_an_error_before_any_case_runs(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[campaign]\nname = "c"\nscenario = "fig3"\nmetrics = ["stable_bool"]\n'
                    '[axes]\n"controller.rate_hz" = [1e9]\n')
    line = _error_of(["campaign", str(path), "--out", str(tmp_path / "out")], capsys)
    assert "[axes] controller.rate_hz: value 1000000000.0 is refused" in line
    assert "accurate up to 200000 Hz" in line
    assert not (tmp_path / "out").exists()  # nothing was started or written
