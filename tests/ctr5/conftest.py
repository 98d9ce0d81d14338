"""Shared fixtures of the ctr5 tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from flexteleop.mechanics.tubes.torsional import TubeRobot

PAIR_FILE = Path(__file__).with_name("pair_rigid.toml")


@pytest.fixture(scope="session")
def fig5() -> TubeRobot:
    return TubeRobot.from_toml("fig5")


@pytest.fixture(scope="session")
def pair_rigid() -> TubeRobot:
    return TubeRobot.from_toml(PAIR_FILE)
