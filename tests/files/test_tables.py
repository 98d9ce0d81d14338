import json

import numpy as np
import pytest

from flexteleop.files import atomic_path, dumps_json, write_csv, write_npz


def test_csv_round_trip_keeps_values_and_header(tmp_path):
    t = np.linspace(0.0, 1.0, 11)
    path = write_csv(tmp_path / "a.csv", {"t_s": t, "fh_N": 2 * np.sin(np.pi * t)})
    header = path.read_text().splitlines()[0]
    assert header == "t_s,fh_N"
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 1], 2 * np.sin(np.pi * t), rtol=1e-11, atol=1e-12)


@pytest.mark.parametrize("name", ["t", "position", "fh_furlong"])
def test_column_without_unit_is_refused(tmp_path, name):
    with pytest.raises(ValueError, match="unit suffix"):
        write_csv(tmp_path / "a.csv", {name: [1.0]})
    assert not list(tmp_path.iterdir())


def test_nan_is_refused_and_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match="NaN"):
        write_csv(tmp_path / "a.csv", {"t_s": [0.0, np.nan]})
    with pytest.raises(ValueError, match="NaN"):
        write_npz(tmp_path / "a.npz", {"t_s": [0.0, np.inf]})
    assert not list(tmp_path.iterdir())


def test_failed_write_keeps_previous_file(tmp_path):
    target = tmp_path / "x.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("crash")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_json_refuses_nan_and_converts_numpy():
    assert json.loads(dumps_json({"a": np.float64(1.5), "b": np.arange(2)})) == {
        "a": 1.5,
        "b": [0, 1],
    }
    with pytest.raises(ValueError, match="non-finite"):
        dumps_json({"a": float("nan")})
