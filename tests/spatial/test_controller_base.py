"""One gains record and eq. (19) written once for both tube models' controllers."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flexteleop.ctr import ConventionalCtrController, CtrGains, PositionExchangeCtrController
from flexteleop.ctr5.controllers import Ctr5Conventional, Ctr5Gains, Ctr5PositionExchange
from flexteleop.errors import ParameterError
from flexteleop.mechanics.tubes.pair import TubePair
from flexteleop.mechanics.tubes.torsional import TubeRobot
from flexteleop.spatial.controllers import SpatialController, SpatialGains

vec = st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3).map(np.array)


@pytest.fixture(scope="module")
def controllers() -> list[SpatialController]:
    pair, robot = TubePair.paper_sec4e(), TubeRobot.from_toml("fig5")
    return [PositionExchangeCtrController(pair), ConventionalCtrController(pair),
            Ctr5PositionExchange(robot), Ctr5Conventional(robot)]


@settings(max_examples=30, deadline=None)
@given(p=vec, q=vec, pd=vec, qd=vec)
def test_master_force_is_eq19(controllers, p, q, pd, qd) -> None:
    """fs = −Kc1 (p − q) − Kc2 (ṗ − q̇), eq. (19), for every controller, from its gains."""
    for c in controllers:
        k1, k2 = np.asarray(c.gains.kc1), np.asarray(c.gains.kc2)
        np.testing.assert_allclose(c.master_force(p, q, pd, qd),
                                   -k1 * (p - q) - k2 * (pd - qd), rtol=1e-14, atol=1e-18)


def test_gains_are_one_record() -> None:
    assert isinstance(CtrGains(), SpatialGains) and isinstance(Ctr5Gains(), SpatialGains)
    assert CtrGains().size == 3 and Ctr5Gains().size == 5
    g = Ctr5Gains().scaled_kc1(2.0)
    assert isinstance(g, Ctr5Gains)
    np.testing.assert_array_equal(g.kc1, 2.0 * np.asarray(Ctr5Gains().kc1))
    np.testing.assert_array_equal(g.kc3, Ctr5Gains().kc3)
    with pytest.raises(ParameterError, match="kc3"):
        CtrGains(kc3=(1.0, 2.0))


def test_gains_of_the_wrong_size_are_refused() -> None:
    with pytest.raises(ParameterError, match="kc3/kc4 need 5"):
        Ctr5PositionExchange(TubeRobot.from_toml("fig5"), Ctr5Gains(kc3=(1.0,) * 3,
                                                                    kc4=(1.0,) * 3))
    with pytest.raises(ParameterError, match="CtrGains"):
        PositionExchangeCtrController(TubePair.paper_sec4e(), Ctr5Gains())  # type: ignore[arg-type]
