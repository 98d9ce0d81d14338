"""Shared checks of the bad-input suite: status, one `error:` line naming the parameter and
what would be accepted, no traceback, no NaN, no file left behind."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from flexteleop.cli.main import cli

_NAN = re.compile(r"\bnan\b", re.IGNORECASE)


def run_cli(args: list[str], out: Path | None = None) -> Result:
    """Invoke the CLI in-process (quiet), with ``--out out`` appended when given."""
    full = ["-q", *map(str, args)]
    if out is not None:
        full += ["--out", str(out)]
    return CliRunner().invoke(cli, full)


def check_refused(res: Result, needles: tuple[str, ...], out: Path | None) -> str:
    """Assert the CLI refused the input cleanly; return the error line."""
    assert res.exit_code == 1, f"exit {res.exit_code}: {res.output}"
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, f"expected one error line, got: {res.stderr!r}"
    line = lines[0]
    assert line.startswith("error: "), line
    assert "Traceback" not in res.output and "internal error" not in line, res.output
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    assert not _NAN.search(res.stdout), res.stdout  # nothing computed is printed
    if out is not None:
        left = list(out.iterdir()) if out.exists() else []
        assert not left, f"files left behind: {left}"
    return line


@pytest.fixture
def out(tmp_path: Path) -> Path:
    """An output folder that does not exist yet (a clean run must not create it)."""
    return tmp_path / "out"
