import json
import os
import stat

import numpy as np
import pytest

from flexteleop.errors import ParameterError
from flexteleop.files import (
    NPZ_PROVENANCE_KEY,
    FileSet,
    check_output_dir,
    provenance,
    write_csv,
    write_json,
    write_npz,
    write_text_atomic,
)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    try:
        yield 0o022
    finally:
        os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_files_get_the_users_umask(tmp_path, mask):
    old = os.umask(mask)
    try:
        paths = [
            write_text_atomic(tmp_path / "a.txt", "x"),
            write_csv(tmp_path / "a.csv", {"t_s": [0.0, 1.0]}),
            write_npz(tmp_path / "a.npz", {"t_s": [0.0, 1.0]}),
            write_json(tmp_path / "a.json", {"a": 1}),
        ]
        fs = FileSet()
        fs.add_text(tmp_path / "b.csv", "t_s\n0\n")
        fs.add_text(tmp_path / "b.json", "{}\n")
        paths += fs.commit()
    finally:
        os.umask(old)
    for p in paths:
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask, p


def test_file_set_commits_json_last_and_leaves_no_temp(tmp_path):
    fs = FileSet()
    fs.add_text(tmp_path / "r.json", "{}\n")
    fs.add_text(tmp_path / "r.csv", "t_s\n0\n")
    fs.add_bytes(tmp_path / "r.npz", b"\x00")
    order = [p.name for p in fs.commit()]
    assert order[-1] == "r.json" and set(order) == {"r.json", "r.csv", "r.npz"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.json", "r.npz"]


def test_file_set_failure_leaves_nothing(tmp_path, monkeypatch):
    fs = FileSet()
    fs.add_text(tmp_path / "r.csv", "t_s\n0\n")
    fs.add_text(tmp_path / "r.json", "{}\n")
    calls = []
    real = os.replace

    def failing_replace(a, b):
        calls.append(b)
        raise KeyboardInterrupt  # as if SIGTERM arrived during the commit

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(KeyboardInterrupt):
        fs.commit()
    monkeypatch.setattr(os, "replace", real)
    assert list(tmp_path.iterdir()) == []  # no *.tmp, no CSV without its JSON


def test_interrupted_write_leaves_no_temp(tmp_path):
    from flexteleop.files import atomic_path

    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "x.csv") as tmp:
        tmp.write_text("partial")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_npz_carries_provenance(tmp_path):
    prov = provenance(command="test", parameters={"rate_hz": 1000.0}, seed=3)
    path = write_npz(tmp_path / "a.npz", {"t_s": np.arange(3.0)}, prov)
    with np.load(path) as z:  # no pickle needed
        back = json.loads(str(z[NPZ_PROVENANCE_KEY]))
    assert back["seed"] == 3 and back["parameters"] == {"rate_hz": 1000.0}
    assert back["producer"] == "flexteleop" and back["version"]


@pytest.mark.parametrize("kind", ["file", "under-file", "proc"])
def test_check_output_dir_refuses_unwritable(tmp_path, kind):
    f = tmp_path / "f"
    f.write_text("x")
    target = {"file": f, "under-file": f / "sub", "proc": "/proc/flexteleop-out"}[kind]
    with pytest.raises(ParameterError, match="--out") as info:
        check_output_dir(target)
    assert "folder" in str(info.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_check_output_dir_read_only(tmp_path, monkeypatch):
    # Root ignores permission bits, so a read-only file system is simulated.
    import errno

    import flexteleop.files.atomic as atomic

    def refuse(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(atomic.os, "open", refuse)
    with pytest.raises(ParameterError, match="Read-only file system"):
        check_output_dir(tmp_path / "new")


def test_check_output_dir_accepts_new_and_existing_and_creates_nothing(tmp_path):
    assert check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert check_output_dir(tmp_path) == tmp_path
    assert list(tmp_path.iterdir()) == []
