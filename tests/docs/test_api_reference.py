"""The documentation site builds without a warning, and its reference covers the API."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _hook():
    path = ROOT / "docs/_hooks/reference.py"
    spec = importlib.util.spec_from_file_location("reference_hook", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
def test_docs_build_strict_without_warnings(tmp_path: Path) -> None:
    # strict: true in mkdocs.yml turns every warning (griffe docstring checks, a page
    # left out of the nav, a broken link or anchor) into a failed build.
    run = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
        cwd=ROOT, capture_output=True, text=True, timeout=600,
    )
    warnings = [line for line in run.stderr.splitlines() if "WARNING" in line]
    assert run.returncode == 0 and not warnings, run.stderr[-3000:]
    assert (tmp_path / "site/reference/flexteleop.onedof/index.html").is_file()


def test_every_public_name_is_documented_once() -> None:
    hook = _hook()
    pages = {pkg: hook.reference_page(pkg, title) for pkg, title in hook.PACKAGES}
    for package, _ in hook.PACKAGES:
        for name, module, obj in hook.public_names(package):
            if not callable(obj):
                assert f"## `{name}`" in pages[package]
                continue
            directive = f"::: {module}.{name}\n"
            homes = [pkg for pkg, text in pages.items() if directive in text]
            assert homes == [hook.home_package(name, module)], (name, homes)


def test_every_guide_page_is_in_the_nav() -> None:
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for page in sorted((ROOT / "docs").glob("*.md")):
        assert f": {page.name}" in nav, page.name
