"""The numbers written in README.md and docs/ are each checked by a named test
(tests/docs/documented_numbers.py)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

from flexteleop.runtime.safety import SafetyConfig
from tests.docs.documented_numbers import CHECKED, DEFINITIONAL, SWEPT

ROOT = Path(__file__).resolve().parents[2]
#: A number as written: space-grouped thousands ("11 258"), or digits with an optional
#: decimal part (a unit after it, "1 s" or "10 %", is not part of the number).
NUMBER = re.compile(r"(?<![\w.])\d{1,3}(?:[ \u2009]\d{3})+(?!\d|\.\d)"
                    r"|(?<![\w.])\d+(?:\.\d+)?(?!\w|\.\d)")


def _occurs(text: str, written: str) -> bool:
    return re.search(r"(?<![\w.])" + re.escape(written) + r"(?![\d])", text) is not None


def _function_source(path: Path, name: str) -> str | None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return ast.get_source_segment(path.read_text(encoding="utf-8"), node)
    return None


@pytest.mark.parametrize(("where", "written"), sorted(CHECKED))
def test_each_registered_number_is_written_and_its_test_mentions_it(where, written):
    assert _occurs((ROOT / where).read_text(encoding="utf-8"), written), (
        f"{written!r} is no longer in {where}: update tests/docs/documented_numbers.py")
    path, name = CHECKED[where, written].split("::")
    src = _function_source(ROOT / path, name)
    assert src is not None, f"{path}::{name} does not exist"
    assert written in src or written.replace(" ", "") in src, (
        f"{path}::{name} does not mention {written!r}")


def _number_part(written: str) -> str:
    m = NUMBER.search(written)
    assert m is not None, written
    return m.group(0)


def _passage(text: str, start: str) -> str:
    i = text.index(start)
    # a bullet or paragraph ends at the next bullet, heading or blank line
    m = re.compile(r"\n(?:\* |#|\s*\n)").search(text, i + len(start))
    return text[i:m.start() if m else len(text)]


@pytest.mark.parametrize(("where", "start"), SWEPT)
def test_every_number_of_a_swept_passage_is_checked(where, start):
    text = (ROOT / where).read_text(encoding="utf-8")
    assert start in text, f"swept passage {start!r} is gone from {where}"
    passage = _passage(text, start)
    # the number part of each registered "number as written" ("1 s" -> "1")
    listed = {_number_part(w) for (f, w) in CHECKED if f == where} | {
        n for (f, n) in DEFINITIONAL if f == where}
    found = [m.group(0) for m in NUMBER.finditer(passage)]
    assert found  # the pattern does see numbers here
    unchecked = sorted({n for n in found if n not in listed})
    assert not unchecked, f"numbers in {where} without a test: {unchecked}"


def test_readme_quotes_the_runtime_defaults():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    ms = SafetyConfig().watchdog_s * 1e3
    assert ms == 30.0
    assert "watchdog (30 ms without a pose is a FAULT)" in readme


def test_the_sweep_sees_every_kind_of_number():
    text = "proposed 4.75 rad/s (0.76 Hz), 11 258 rad/s, 240 of 240, within 10 %; is 5. kc1"
    assert [m.group(0) for m in NUMBER.finditer(text)] == [
        "4.75", "0.76", "11 258", "240", "240", "10", "5"]
