"""Shared fixtures for the CTR teleoperation tests."""

import numpy as np
import pytest

from flexteleop.mechanics.tubes.pair import PAPER_SEC4E_INITIAL_JOINTS, TubePair


@pytest.fixture(scope="session")
def pair():
    return TubePair.paper_sec4e()


@pytest.fixture(scope="session")
def joints0():
    return np.asarray(PAPER_SEC4E_INITIAL_JOINTS, dtype=float)
